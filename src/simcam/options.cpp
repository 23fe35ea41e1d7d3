// Parsing and checks of the simulated cameras' options: pure code, no Aravis.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

#include "planepose/simcam.hpp"

namespace planepose {

namespace {

// The fake camera's sensor (arvfakecamera.h: ARV_FAKE_CAMERA_SENSOR_WIDTH/HEIGHT) and the
// room for its serial number in the GigE Vision bootstrap registers (16 bytes with the NUL).
constexpr int kFakeSensorSize = 2048;
constexpr size_t kMaxSerialLength = 15;

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

bool parse_number(const std::string& s, double* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double d = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno != 0 || !std::isfinite(d)) return false;
  *out = d;
  return true;
}

std::string camera_list(const Rig& rig) {
  std::string out;
  for (const Camera& c : rig.cameras) out += (out.empty() ? "" : ", ") + c.id;
  return out.empty() ? "none" : out;
}

std::string window_text(const Rig& rig, const FaultWindow& w) {
  const std::string cam = w.camera >= 0 && w.camera < static_cast<int>(rig.cameras.size())
                              ? rig.cameras[static_cast<size_t>(w.camera)].id
                              : std::to_string(w.camera);
  return cam + ":" + num(w.start_s) + ":" + num(w.length_s);
}

std::string check_windows(const std::string& flag, const std::vector<FaultWindow>& windows,
                          const Rig& rig) {
  for (size_t i = 0; i < windows.size(); ++i) {
    const FaultWindow& w = windows[i];
    const std::string head = "--" + flag + " " + window_text(rig, w) + ": ";
    if (w.camera < 0 || w.camera >= static_cast<int>(rig.cameras.size()))
      return head + "no camera with index " + std::to_string(w.camera) +
             " (cameras: " + camera_list(rig) + ")";
    if (!(w.start_s >= 0.0) || !std::isfinite(w.start_s))
      return head + "START must be a number of seconds >= 0";
    if (!(w.length_s > 0.0) || !std::isfinite(w.length_s))
      return head + "LENGTH must be a number of seconds > 0";
    // Overlapping windows of one camera would make "comes back" ambiguous.
    for (size_t j = 0; j < i; ++j) {
      const FaultWindow& o = windows[j];
      if (o.camera == w.camera && w.start_s < o.start_s + o.length_s &&
          o.start_s < w.start_s + w.length_s)
        return head + "overlaps --" + flag + " " + window_text(rig, o);
    }
  }
  return {};
}

// The camera `name` (an id, or a 0-based index) of the rig; throws naming it after `head`.
int camera_named(const Rig& rig, const std::string& name, const std::string& head) {
  for (size_t i = 0; i < rig.cameras.size(); ++i)
    if (rig.cameras[i].id == name) return static_cast<int>(i);
  if (!name.empty() && name.find_first_not_of("0123456789") == std::string::npos) {
    const unsigned long index = std::strtoul(name.c_str(), nullptr, 10);
    if (index < rig.cameras.size()) return static_cast<int>(index);
  }
  throw std::invalid_argument(head + "no camera '" + name + "' in the config (cameras: " +
                              camera_list(rig) + ", or their 0-based index)");
}

}  // namespace

const char* to_string(ThreadPriority p) {
  switch (p) {
    case ThreadPriority::kRealtime:
      return "SCHED_RR 20";
    case ThreadPriority::kHigh:
      return "nice -10";
    case ThreadPriority::kNormal:
      break;
  }
  return "normal priority";
}

FaultWindow parse_fault_window(const std::string& flag, const std::string& value, const Rig& rig) {
  const std::string head = "--" + flag + " " + value + ": ";
  // Split from the right: a camera id may itself contain ':'.
  const size_t b = value.rfind(':');
  const size_t a = b == std::string::npos || b == 0 ? std::string::npos : value.rfind(':', b - 1);
  if (a == std::string::npos)
    throw std::invalid_argument(head +
                                "expected CAMERA:START:LENGTH (a camera id or 0-based index, "
                                "then seconds from the start and a duration in seconds)");
  const std::string cam = value.substr(0, a);
  const std::string start = value.substr(a + 1, b - a - 1);
  const std::string length = value.substr(b + 1);

  FaultWindow w;
  w.camera = camera_named(rig, cam, head);
  if (!parse_number(start, &w.start_s) || w.start_s < 0.0)
    throw std::invalid_argument(head + "START must be a number of seconds >= 0, got '" + start +
                                "'");
  if (!parse_number(length, &w.length_s) || w.length_s <= 0.0)
    throw std::invalid_argument(head + "LENGTH must be a number of seconds > 0, got '" + length +
                                "'");
  return w;
}

LossWindow parse_loss_window(const std::string& value, const Rig& rig) {
  const std::string head = "--lose " + value + ": ";
  // The rate is the last field; what is before it is a --pause/--freeze window (whose own
  // messages then name --lose and the whole value).
  const size_t d = value.rfind(':');
  const std::string window = d == std::string::npos ? std::string() : value.substr(0, d);
  if (d == std::string::npos || std::count(window.begin(), window.end(), ':') < 2)
    throw std::invalid_argument(head +
                                "expected CAMERA:START:LENGTH:PERMIL (a camera id or 0-based "
                                "index, seconds from the start, a duration in seconds, then "
                                "packets lost per thousand)");
  LossWindow w;
  try {
    w.window = parse_fault_window("lose", window, rig);
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what(), inner = "--lose " + window + ": ";
    throw std::invalid_argument(head + what.substr(what.rfind(inner, 0) == 0 ? inner.size() : 0));
  }
  const std::string rate = value.substr(d + 1);
  if (!parse_number(rate, &w.permil) || w.permil < 0.0 || w.permil > 1000.0)
    throw std::invalid_argument(head +
                                "PERMIL must be packets lost per thousand, a number in "
                                "[0, 1000] (fractions allowed), got '" +
                                rate + "'");
  return w;
}

double parse_lost_packets(const std::string& value) {
  double permil = 0.0;
  if (!parse_number(value, &permil) || permil < 0.0 || permil > 1000.0)
    throw std::invalid_argument(
        "--lost-packets: expected packets lost per thousand, a number in "
        "[0, 1000] (fractions allowed), got '" +
        value + "'");
  return permil;
}

int64_t sim_period_ns(const Rig& rig) {
  if (rig.cameras.empty()) throw std::invalid_argument("the rig has no cameras to simulate");
  const double rate = rig.cameras.front().rate_hz;
  for (const Camera& c : rig.cameras)
    if (c.rate_hz != rate)
      throw std::invalid_argument("cameras " + rig.cameras.front().id + " and " + c.id +
                                  " run at " + num(rate) + " and " + num(c.rate_hz) +
                                  " Hz; the simulated cameras share one time grid, so their "
                                  "rate_hz must be equal");
  // The fake camera holds its frame period in whole microseconds.
  const double period_us = 1e6 / rate;
  const double whole = std::round(period_us);
  if (!(rate > 0.0) || whole < 1.0 || std::abs(period_us - whole) > 1e-6)
    throw std::invalid_argument("rate_hz " + num(rate) +
                                ": the fake camera's frame period is a "
                                "whole number of microseconds, and 1e6 / " +
                                num(rate) + " = " + num(period_us) + " is not");
  return static_cast<int64_t>(whole) * 1000;
}

std::string SimOptions::check(const Rig& rig) const {
  try {
    sim_period_ns(rig);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  for (const Camera& c : rig.cameras) {
    const std::string head = "camera " + c.id + ": ";
    if (c.address.empty())
      return head + "a simulated camera needs an 'address' (the fake camera serves on it)";
    if (c.model.width < 1 || c.model.height < 1 || c.model.width > kFakeSensorSize ||
        c.model.height > kFakeSensorSize)
      return head + "resolution " + std::to_string(c.model.width) + "x" +
             std::to_string(c.model.height) + " does not fit the fake camera's " +
             std::to_string(kFakeSensorSize) + "x" + std::to_string(kFakeSensorSize) + " sensor";
    const std::string serial = c.serial.empty() ? c.id : c.serial;
    if (serial.size() > kMaxSerialLength)
      return head + "serial '" + serial + "' is longer than the " +
             std::to_string(kMaxSerialLength) + " characters GigE Vision allows";
  }
  for (size_t i = 0; i < rig.cameras.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (rig.cameras[i].address == rig.cameras[j].address)
        return "cameras " + rig.cameras[j].id + " and " + rig.cameras[i].id +
               " share the address " + rig.cameras[i].address +
               "; each fake camera needs its own (GVCP has one port)";
  if (!(lost_packets_permil >= 0.0 && lost_packets_permil <= 1000.0))
    return "--lost-packets: expected a number in [0, 1000], found " + num(lost_packets_permil);
  if (!(duration_s >= 0.0) || !std::isfinite(duration_s))
    return "--duration: expected a number of seconds > 0, found " + num(duration_s);
  if (std::string e = check_windows("pause", pauses, rig); !e.empty()) return e;
  if (std::string e = check_windows("freeze", freezes, rig); !e.empty()) return e;
  if (std::string e = check_windows("hold", holds, rig); !e.empty()) return e;
  std::vector<FaultWindow> loss_windows;
  for (const LossWindow& l : losses) {
    if (!(l.permil >= 0.0 && l.permil <= 1000.0))
      return "--lose " + window_text(rig, l.window) + ":" + num(l.permil) +
             ": PERMIL must be a number in [0, 1000]";
    loss_windows.push_back(l.window);
  }
  if (std::string e = check_windows("lose", loss_windows, rig); !e.empty()) return e;
  for (const auto& [camera, clock] : clocks)
    if (clock.ptp && (clock.host || clock.tick_hz != 1'000'000'000))
      return "--camera-clock " + rig.cameras[static_cast<size_t>(camera)].id +
             ": a PTP camera counts nanoseconds (tick_hz 1e9, not host)";
  // One pulse generator drives the rig's trigger lines, and the truth follows its pulses: a
  // camera of the same rig on another clock (free-run, software) would never pair with them.
  int lined = 0;
  for (const Camera& c : rig.cameras) lined += trigger_line(c.trigger) >= 0 ? 1 : 0;
  if (lined != 0 && lined != static_cast<int>(rig.cameras.size()))
    for (const Camera& c : rig.cameras)
      if (trigger_line(c.trigger) < 0)
        return "camera " + c.id + ": trigger " + to_string(c.trigger) +
               ", while others of the rig are on trigger lines; the simulated rig's cameras are "
               "all on trigger lines (one pulse generator fires them) or none";
  const int64_t period = sim_period_ns(rig);
  if (trigger) {
    if (lined == 0)
      return "--trigger-jitter-us/--trigger-drift-ppm: no camera of the rig is on a trigger line "
             "(trigger: line0..line3), so there is no pulse generator to set";
    if (!(trigger->jitter_us >= 0.0) || trigger->jitter_us * 1e3 * 4.0 > period / 4.0)
      return "--trigger-jitter-us: expected a number >= 0 of at most a sixteenth of the frame "
             "period (" +
             num(static_cast<double>(period) / 16e3) + " us; pulses stay in order), found " +
             num(trigger->jitter_us);
    if (!(std::abs(trigger->drift_ppm) <= 1000.0))
      return "--trigger-drift-ppm: expected a number in [-1000, 1000], found " +
             num(trigger->drift_ppm);
  }
  for (const auto& [camera, permil] : drop_triggers) {
    if (camera < 0 || camera >= static_cast<int>(rig.cameras.size()))
      return "--drop-trigger: no camera with index " + std::to_string(camera) +
             " (cameras: " + camera_list(rig) + ")";
    const Camera& c = rig.cameras[static_cast<size_t>(camera)];
    if (trigger_line(c.trigger) < 0)
      return "--drop-trigger " + c.id + ":" + num(permil) + ": camera " + c.id + " has trigger " +
             to_string(c.trigger) +
             "; only a camera on a trigger line (line0..line3) misses pulses";
    if (!(permil >= 0.0 && permil <= 1000.0))
      return "--drop-trigger " + c.id + ":" + num(permil) +
             ": PERMIL must be a number in [0, 1000]";
  }
  return {};
}

int64_t TriggerPulses::at(int64_t origin_ns, int64_t period_ns, int64_t k, uint64_t seed) const {
  const int64_t nominal = k * period_ns;
  int64_t t = origin_ns + nominal + std::llround(static_cast<double>(nominal) * drift_ppm * 1e-6);
  if (jitter_us > 0.0) {
    // Keyed by the pulse, so that the truth and the generator agree on it without talking.
    std::mt19937_64 rng(seed * 6364136223846793005u +
                        static_cast<uint64_t>(k) * 1442695040888963407u + 29u);
    const double z = std::clamp(std::normal_distribution<double>(0.0, 1.0)(rng), -4.0, 4.0);
    t += std::llround(z * jitter_us * 1e3);
  }
  return t;
}

double default_trigger_drift_ppm(uint64_t seed) {
  std::mt19937_64 rng(seed * 2862933555777941757u + 3037000493u);
  const double ppm = std::uniform_real_distribution<double>(1.0, 10.0)(rng);
  return (rng() & 1u) != 0 ? ppm : -ppm;
}

bool trigger_dropped(uint64_t seed, int camera, int64_t k, double permil) {
  if (!(permil > 0.0)) return false;
  std::mt19937_64 rng(seed * 1181783497276652981u +
                      static_cast<uint64_t>(camera) * 7046029254386353131u +
                      static_cast<uint64_t>(k) * 2654435761u + 101u);
  return std::uniform_real_distribution<double>(0.0, 1000.0)(rng) < permil;
}

std::pair<int, double> parse_drop_trigger(const std::string& value, const Rig& rig) {
  const std::string head = "--drop-trigger " + value + ": ";
  const size_t colon = value.rfind(':');
  if (colon == std::string::npos)
    throw std::invalid_argument(head +
                                "expected CAMERA:PERMIL (a camera id or 0-based index, then the "
                                "pulses it misses per thousand)");
  const int camera = camera_named(rig, value.substr(0, colon), head);
  double permil = 0.0;
  const std::string rate = value.substr(colon + 1);
  if (!parse_number(rate, &permil) || permil < 0.0 || permil > 1000.0)
    throw std::invalid_argument(head +
                                "PERMIL must be pulses missed per thousand, a number in "
                                "[0, 1000] (fractions allowed), got '" +
                                rate + "'");
  return {camera, permil};
}

namespace {

// `text` with the one element that starts at `open` (up to and including `close` after it)
// replaced by `with`; throws naming the element when there is not exactly one.
std::string replace_element(const std::string& text, const std::string& open,
                            const std::string& close, const std::string& with) {
  const size_t a = text.find(open);
  if (a == std::string::npos || text.find(open, a + 1) != std::string::npos)
    throw std::runtime_error(
        "the fake camera's GenICam description has no single '" + open +
        "' (another Aravis version than 0.8.26?); the simulated cameras cannot serve theirs");
  const size_t b = text.find(close, a);
  if (b == std::string::npos)
    throw std::runtime_error("the fake camera's GenICam description: '" + open + "' never ends");
  return text.substr(0, a) + with + text.substr(b + close.size());
}

std::string hex(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%x", v);
  return buf;
}

}  // namespace

// The PTP nodes: SFNC's names, or the older GigE Vision ones (no data-set latch; read live).
static std::string ptp_nodes(bool legacy) {
  const std::string enable = legacy ? "GevIEEE1588" : "PtpEnable";
  const std::string status = legacy ? "GevIEEE1588Status" : "PtpStatus";
  const std::string offset = legacy ? "GevIEEE1588OffsetFromMaster" : "PtpOffsetFromMaster";
  auto int_reg = [](const std::string& name, uint32_t address, int length, const char* access,
                    const char* sign) {
    return "\t<IntReg Name=\"" + name + "\" NameSpace=\"Custom\">\n\t\t<Address>" + hex(address) +
           "</Address>\n\t\t<Length>" + std::to_string(length) + "</Length>\n\t\t<AccessMode>" +
           access + "</AccessMode>\n\t\t<pPort>Device</pPort>\n\t\t<Sign>" + sign +
           "</Sign>\n\t\t<Endianess>BigEndian</Endianess>\n\t</IntReg>\n\n";
  };
  std::string entries;
  for (uint32_t v = 0; v <= static_cast<uint32_t>(SimPtpStatus::kSlave); ++v)
    entries += "\t\t<EnumEntry Name=\"" + std::string(to_string(static_cast<SimPtpStatus>(v))) +
               "\" NameSpace=\"Standard\">\n\t\t\t<Value>" + std::to_string(v) +
               "</Value>\n\t\t</EnumEntry>\n";
  std::string xml =
      "\t<!-- PTP (IEEE 1588), served by planepose sim -->\n\n"
      "\t<Boolean Name=\"" +
      enable +
      "\" NameSpace=\"Standard\">\n\t\t<pValue>PlaneposePtpEnableRegister</pValue>\n"
      "\t\t<OnValue>1</OnValue>\n\t\t<OffValue>0</OffValue>\n\t</Boolean>\n\n" +
      int_reg("PlaneposePtpEnableRegister", kSimPtpEnableRegister, 4, "RW", "Unsigned") +
      "\t<Enumeration Name=\"" + status + "\" NameSpace=\"Standard\">\n" + entries +
      "\t\t<pValue>PlaneposePtpStatusRegister</pValue>\n\t</Enumeration>\n\n" +
      int_reg("PlaneposePtpStatusRegister", kSimPtpStatusRegister, 4, "RO", "Unsigned") +
      "\t<Integer Name=\"" + offset +
      "\" NameSpace=\"Standard\">\n\t\t<pValue>PlaneposePtpOffsetRegister</pValue>\n"
      "\t</Integer>\n\n" +
      int_reg("PlaneposePtpOffsetRegister", kSimPtpOffsetRegister, 8, "RO", "Signed");
  if (!legacy)
    xml +=
        "\t<Command Name=\"PtpDataSetLatch\" NameSpace=\"Standard\">\n"
        "\t\t<pValue>PlaneposePtpLatchRegister</pValue>\n\t\t<CommandValue>1</CommandValue>\n"
        "\t</Command>\n\n" +
        int_reg("PlaneposePtpLatchRegister", kSimPtpLatchRegister, 4, "WO", "Unsigned");
  return xml;
}

std::string sim_genicam_xml(const std::string& stock, bool legacy_ptp) {
  std::string entries;
  for (int line = 0; line < 4; ++line)
    entries += "\t\t<EnumEntry Name=\"Line" + std::to_string(line) +
               "\" NameSpace=\"Standard\">\n\t\t\t<Value>" + std::to_string(line) +
               "</Value>\n\t\t</EnumEntry>\n";
  entries += "\t\t<EnumEntry Name=\"Software\" NameSpace=\"Standard\">\n\t\t\t<Value>" +
             std::to_string(kSimTriggerSourceSoftware) + "</Value>\n\t\t</EnumEntry>\n";
  std::string xml = replace_element(
      stock, "<Enumeration Name=\"TriggerSource\"", "</Enumeration>",
      "<Enumeration Name=\"TriggerSource\" NameSpace=\"Standard\">\n"
      "\t\t<DisplayName>Trigger source</DisplayName>\n" +
          entries +
          "\t\t<pValue>PlaneposeTriggerSourceRegister</pValue>\n"
          "\t</Enumeration>\n\n"
          "\t<IntReg Name=\"PlaneposeTriggerSourceRegister\" NameSpace=\"Custom\">\n"
          "\t\t<Address>" +
          hex(kSimTriggerSourceRegister) +
          "</Address>\n"
          "\t\t<pIndex Offset=\"0x20\">TriggerSelectorInteger</pIndex>\n"
          "\t\t<Length>4</Length>\n\t\t<AccessMode>RW</AccessMode>\n\t\t<pPort>Device</pPort>\n"
          "\t\t<Sign>Unsigned</Sign>\n\t\t<Endianess>BigEndian</Endianess>\n"
          "\t</IntReg>");
  xml = replace_element(xml, "<IntReg Name=\"TriggerSoftwareCommandRegister\"", "</IntReg>",
                        "<IntReg Name=\"TriggerSoftwareCommandRegister\" NameSpace=\"Custom\">\n"
                        "\t\t<Address>" +
                            hex(kSimTriggerSoftwareRegister) +
                            "</Address>\n"
                            "\t\t<Length>4</Length>\n\t\t<AccessMode>WO</AccessMode>\n"
                            "\t\t<pPort>Device</pPort>\n\t\t<Sign>Unsigned</Sign>\n"
                            "\t\t<Endianess>BigEndian</Endianess>\n\t</IntReg>");
  const std::string end = "</RegisterDescription>";
  const size_t at = xml.rfind(end);
  if (at == std::string::npos)
    throw std::runtime_error("the fake camera's GenICam description has no '" + end + "'");
  xml.insert(at, ptp_nodes(legacy_ptp));
  return xml;
}

}  // namespace planepose

namespace planepose {

const char* to_string(SimPtpStatus s) {
  switch (s) {
    case SimPtpStatus::kInitializing:
      return "Initializing";
    case SimPtpStatus::kFaulty:
      return "Faulty";
    case SimPtpStatus::kDisabled:
      return "Disabled";
    case SimPtpStatus::kListening:
      return "Listening";
    case SimPtpStatus::kPreMaster:
      return "PreMaster";
    case SimPtpStatus::kMaster:
      return "Master";
    case SimPtpStatus::kPassive:
      return "Passive";
    case SimPtpStatus::kUncalibrated:
      return "Uncalibrated";
    case SimPtpStatus::kSlave:
      return "Slave";
  }
  return "Faulty";
}

SimPtpStatus CameraClock::ptp_status(int64_t host_ns, int64_t ptp_enabled_ns,
                                     double* servo_error_ns) const {
  *servo_error_ns = 0;
  if (ptp_enabled_ns == 0) return SimPtpStatus::kDisabled;
  const int64_t step_ns = ptp_enabled_ns + std::llround(ptp_listen_s * 1e9);
  if (!ptp || host_ns < step_ns) return SimPtpStatus::kListening;
  *servo_error_ns = ptp_step_error_ns *
                    std::exp(-static_cast<double>(host_ns - step_ns) * 1e-9 / kSimPtpServoTauS);
  return std::abs(*servo_error_ns) < kSimPtpSlaveNs ? SimPtpStatus::kSlave
                                                    : SimPtpStatus::kUncalibrated;
}

uint64_t CameraClock::ticks_at(int64_t host_ns, int64_t start_ns, int64_t ptp_enabled_ns) const {
  if (host) return static_cast<uint64_t>(host_ns);
  double servo_ns = 0;
  const SimPtpStatus status = ptp_status(host_ns, ptp_enabled_ns, &servo_ns);
  if (status == SimPtpStatus::kUncalibrated || status == SimPtpStatus::kSlave)
    // The master's TAI in ns (a PTP camera counts ns: its tick frequency is 1 GHz, check()).
    return static_cast<uint64_t>(host_ns + kSimTaiMinusUtcS * 1'000'000'000 +
                                 std::llround(ptp_error_ns + servo_ns));
  // In long double: 1e18 ns keep 19 digits, a tick of 1 ns among them.
  const long double camera_s =
      static_cast<long double>(offset_s) + static_cast<long double>(host_ns - start_ns) * 1e-9L *
                                               (1.0L + static_cast<long double>(drift_ppm) * 1e-6L);
  return camera_s <= 0 ? 0 : static_cast<uint64_t>(camera_s * static_cast<long double>(tick_hz));
}

CameraClock default_camera_clock(uint64_t seed, int index, bool ptp) {
  std::mt19937_64 rng(seed * 7919u + static_cast<uint64_t>(index) * 104729u + 17u);
  std::uniform_real_distribution<double> offset(100.0, 1000.0), drift(20.0, 50.0);
  auto sign = [&rng] { return (rng() & 1u) != 0 ? 1.0 : -1.0; };
  CameraClock c;
  c.offset_s = offset(rng);
  c.drift_ppm = drift(rng) * sign();
  if (ptp) {
    // Drawn after the counter's, so that --ptp leaves each camera's counter as it was.
    c.ptp = true;
    c.ptp_error_ns = std::uniform_real_distribution<double>(1000.0, 5000.0)(rng) * sign();
    c.ptp_listen_s = std::uniform_real_distribution<double>(1.5, 2.5)(rng);
    c.ptp_step_error_ns = std::uniform_real_distribution<double>(50e3, 200e3)(rng) * sign();
  }
  return c;
}

std::pair<int, CameraClock> parse_camera_clock(const std::string& value, const Rig& rig) {
  const std::string head = "--camera-clock " + value + ": ";
  const size_t colon = value.rfind(':');
  if (colon == std::string::npos)
    throw std::invalid_argument(head +
                                "expected CAMERA:host or "
                                "CAMERA:offset_s=S,drift_ppm=P,tick_hz=F,jitter_ns=J");
  const int camera = camera_named(rig, value.substr(0, colon), head);
  CameraClock clock;  // what is not given: offset 0, 0 ppm, 1 GHz, no jitter
  const std::string spec = value.substr(colon + 1);
  if (spec == "host") {
    clock.host = true;
    return {camera, clock};
  }
  size_t at = 0;
  while (at <= spec.size()) {
    const size_t comma = std::min(spec.find(',', at), spec.size());
    const std::string item = spec.substr(at, comma - at);
    const size_t eq = item.find('=');
    const std::string key = item.substr(0, eq),
                      text = eq == std::string::npos ? "" : item.substr(eq + 1);
    double v = 0;
    if (eq == std::string::npos || !parse_number(text, &v))
      throw std::invalid_argument(head + "'" + item +
                                  "': expected KEY=NUMBER with KEY offset_s, drift_ppm, tick_hz, "
                                  "jitter_ns, ptp, ptp_error_ns, ptp_listen_s or "
                                  "ptp_step_error_ns");
    if (key == "offset_s" && v >= 0 && v < 1e9) {
      clock.offset_s = v;
    } else if (key == "drift_ppm" && std::abs(v) <= 1000) {
      clock.drift_ppm = v;
    } else if (key == "tick_hz" && v >= 1e3 && v <= 1e10 && v == std::floor(v)) {
      clock.tick_hz = static_cast<uint64_t>(v);
    } else if (key == "jitter_ns" && v >= 0 && v <= 1e7) {
      clock.jitter_ns = v;
    } else if (key == "ptp" && (v == 0 || v == 1)) {
      clock.ptp = v == 1;
    } else if (key == "ptp_error_ns" && std::abs(v) <= 1e9) {
      clock.ptp_error_ns = v;
    } else if (key == "ptp_listen_s" && v >= 0 && v <= 3600) {
      clock.ptp_listen_s = v;
    } else if (key == "ptp_step_error_ns" && std::abs(v) <= 1e9) {
      clock.ptp_step_error_ns = v;
    } else {
      throw std::invalid_argument(
          head + "'" + item +
          "': expected offset_s in [0, 1e9), drift_ppm in [-1000, 1000], tick_hz a whole number "
          "in [1e3, 1e10], jitter_ns in [0, 1e7], ptp 0 or 1, ptp_error_ns and "
          "ptp_step_error_ns in [-1e9, 1e9] or ptp_listen_s in [0, 3600]");
    }
    at = comma + 1;
  }
  return {camera, clock};
}

}  // namespace planepose

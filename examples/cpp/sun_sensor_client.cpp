// sun_sensor_client: the smallest useful optical stimulator client of planepose.
//
// It subscribes to the pose, health and rig channels, and at its own 50 Hz clock asks the
// client helper (planepose/client.hpp) for the body attitude at that instant: interpolated
// between poses, or extrapolated past the newest one with its rates. It turns a fixed sun
// direction into the body frame, where a sun sensor would see it, and prints one line per tick:
//
//   utime_us status kind horizon_ms sun_x sun_y sun_z sigma_deg why
//
// The sun is fixed in the hall's surveyed frame (site: z up): `--sun X,Y,Z` there, or
// `--sun-azimuth-deg A --sun-elevation-deg E` (azimuth clockwise from true north, seen from
// above). The daemon's rig message (PLANEPOSE_RIG) gives site_from_world, world_from_ground and
// north; until it has come, or when the rig has no survey, the answers are INVALID.
// `--frame ground` takes `--sun` in the ground frame (the poses' own) instead, and needs no rig.
//
// status is OK, DEGRADED or INVALID (a stimulator must not render a non-OK answer as if it
// were one); kind and horizon_ms say how the answer was made (INTERPOLATED between two poses,
// EXTRAPOLATED or HELD past the newest pose by horizon_ms); sigma_deg is the attitude's
// standard uncertainty (square root of the rotation covariance's trace). The rig and health
// state changes go to stderr.
//
//   sun_sensor_client [--url URL] [--source-id ID] [--frame site|ground] [--sun X,Y,Z]
//                     [--sun-azimuth-deg A --sun-elevation-deg E] [--rate-hz 50]
//                     [--duration S] [--lead-ms MS] [--max-extrapolation-ms 30]
#include <lcm/lcm-cpp.hpp>
#include <planepose/client.hpp>
#include <planepose/health_t.hpp>
#include <planepose/pose_t.hpp>
#include <planepose/rig_t.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop.store(true);
}

struct Args {
  std::string url;  // empty: LCM's default (LCM_DEFAULT_URL or its multicast group)
  std::string source_id;
  bool site = true;                               // --frame site (default) or ground
  double sun[3] = {0.0, 0.5, -1.0};               // in that frame; normalised below
  double azimuth_deg = NAN, elevation_deg = NAN;  // instead of sun, in the site frame
  double rate_hz = 50.0;
  double duration_s = 0.0;  // 0: until SIGINT/SIGTERM
  double lead_ms = 0.0;     // ask for the attitude this far ahead of the tick (display latency)
  double max_extrapolation_ms = 30.0;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr,
               "sun_sensor_client: %s\n"
               "usage: sun_sensor_client [--url URL] [--source-id ID] [--frame site|ground] "
               "[--sun X,Y,Z] [--sun-azimuth-deg A --sun-elevation-deg E] [--rate-hz HZ] "
               "[--duration S] [--lead-ms MS] [--max-extrapolation-ms MS]\n",
               why);
  std::exit(2);
}

double number(const char* key, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v))
    usage((std::string(key) + ": expected a number, found '" + text + "'").c_str());
  return v;
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) usage((k + ": a value expected").c_str());
    const char* v = argv[++i];
    if (k == "--url") {
      a.url = v;
    } else if (k == "--source-id") {
      a.source_id = v;
    } else if (k == "--frame") {
      if (std::strcmp(v, "site") != 0 && std::strcmp(v, "ground") != 0)
        usage("--frame: expected site or ground");
      a.site = std::strcmp(v, "site") == 0;
    } else if (k == "--sun-azimuth-deg") {
      a.azimuth_deg = number("--sun-azimuth-deg", v);
    } else if (k == "--sun-elevation-deg") {
      a.elevation_deg = number("--sun-elevation-deg", v);
      if (std::abs(a.elevation_deg) > 90) usage("--sun-elevation-deg: expected -90..90");
    } else if (k == "--sun") {
      if (std::sscanf(v, "%lf,%lf,%lf", &a.sun[0], &a.sun[1], &a.sun[2]) != 3)
        usage("--sun: expected X,Y,Z");
    } else if (k == "--rate-hz") {
      a.rate_hz = number("--rate-hz", v);
      if (a.rate_hz <= 0 || a.rate_hz > 1000) usage("--rate-hz: expected 0 < HZ <= 1000");
    } else if (k == "--duration") {
      a.duration_s = number("--duration", v);
    } else if (k == "--lead-ms") {
      a.lead_ms = number("--lead-ms", v);
    } else if (k == "--max-extrapolation-ms") {
      a.max_extrapolation_ms = number("--max-extrapolation-ms", v);
    } else {
      usage(("unknown option " + k).c_str());
    }
  }
  if (std::isnan(a.azimuth_deg) != std::isnan(a.elevation_deg))
    usage("--sun-azimuth-deg and --sun-elevation-deg go together");
  if (!std::isnan(a.azimuth_deg) && !a.site)
    usage("--sun-azimuth-deg: an azimuth is from north, in the site frame (not --frame ground)");
  const double n = std::sqrt(a.sun[0] * a.sun[0] + a.sun[1] * a.sun[1] + a.sun[2] * a.sun[2]);
  if (!(n > 0)) usage("--sun: the direction must not be zero");
  for (double& c : a.sun) c /= n;
  return a;
}

// v_source = R^T v_target for the rotation R = target_from_source, given as the unit
// quaternion w, x, y, z (pose_t and rig_t carry rotations so).
void rotate_back(const double q[4], const double v[3], double out[3]) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
  double t[3];
  for (int j = 0; j < 3; ++j) t[j] = r[0][j] * v[0] + r[1][j] * v[1] + r[2][j] * v[2];
  for (int j = 0; j < 3; ++j) out[j] = t[j];
}

const char* status_name(int s) {
  switch (s) {
    case planepose::client::Answer::OK:
      return "OK";
    case planepose::client::Answer::DEGRADED:
      return "DEGRADED";
    default:
      return "INVALID";
  }
}

const char* kind_name(int k) {
  switch (k) {
    case planepose::client::Answer::INTERPOLATED:
      return "INTERPOLATED";
    case planepose::client::Answer::EXTRAPOLATED:
      return "EXTRAPOLATED";
    case planepose::client::Answer::HELD:
      return "HELD";
    default:
      return "NONE";
  }
}

const char* health_name(int s) {
  switch (s) {
    case planepose::health_t::OK:
      return "OK";
    case planepose::health_t::DEGRADED:
      return "DEGRADED";
    case planepose::health_t::ERROR:
      return "ERROR";
    case planepose::health_t::STARTING:
      return "STARTING";
    default:
      return "?";
  }
}

class Client {
 public:
  Client(const Args& args, lcm::LCM& lcm) : args_(args), buffer_(options(args)) {
    lcm.subscribe("PLANEPOSE_POSE", &Client::on_pose, this);
    lcm.subscribe("PLANEPOSE_HEALTH", &Client::on_health, this);
    lcm.subscribe("PLANEPOSE_RIG", &Client::on_rig, this);
    if (!args.site)
      for (int i = 0; i < 3; ++i) sun_in_ground_[i] = args.sun[i];
  }
  // The answer at `utime`, and the sun in the body frame (NaN when there is no answer, or no
  // rig to put the site's sun into the ground frame: then *why says so).
  planepose::client::Answer at(int64_t utime, double sun_in_body[3]) {
    std::lock_guard<std::mutex> lock(mu_);
    planepose::client::Answer a = buffer_.at(utime);
    for (int i = 0; i < 3; ++i) sun_in_body[i] = NAN;
    if (std::isnan(sun_in_ground_[0])) {
      a.status = planepose::client::Answer::INVALID;
      a.why = "no rig_t with a surveyed site frame (and north, for an azimuth) yet";
    } else if (a.status != planepose::client::Answer::INVALID) {
      rotate_back(a.orientation, sun_in_ground_, sun_in_body);
    }
    return a;
  }

 private:
  static planepose::client::Options options(const Args& a) {
    planepose::client::Options o;
    o.max_extrapolation_ms = a.max_extrapolation_ms;
    return o;
  }
  void on_pose(const lcm::ReceiveBuffer*, const std::string&, const planepose::pose_t* m) {
    if (m->source_id != args_.source_id) return;  // another daemon's vehicle
    std::lock_guard<std::mutex> lock(mu_);
    buffer_.add(*m);
  }
  // The site's sun in the ground frame: R_world_from_ground^T R_site_from_world^T sun_in_site.
  void on_rig(const lcm::ReceiveBuffer*, const std::string&, const planepose::rig_t* m) {
    if (m->source_id != args_.source_id || !args_.site) return;
    std::lock_guard<std::mutex> lock(mu_);
    if (m->config_hash != rig_hash_)
      std::fprintf(stderr, "sun_sensor_client: rig from %s, config %s, site frame %s\n",
                   m->version.c_str(), m->config_hash.c_str(),
                   m->has_site ? "surveyed" : "not surveyed (frames.site_from_world)");
    rig_hash_ = m->config_hash;
    if (!m->has_site) return;
    double sun_in_site[3] = {args_.sun[0], args_.sun[1], args_.sun[2]};
    if (!std::isnan(args_.azimuth_deg)) {
      if (!std::isfinite(m->north_azimuth_deg)) return;  // no north: no azimuth
      // North is north_azimuth_deg from site +x towards +y (z up); an azimuth turns clockwise
      // from north seen from above, that is towards -y of north's direction.
      const double d2r = M_PI / 180.0;
      const double heading = (m->north_azimuth_deg - args_.azimuth_deg) * d2r;
      const double el = args_.elevation_deg * d2r;
      sun_in_site[0] = std::cos(el) * std::cos(heading);
      sun_in_site[1] = std::cos(el) * std::sin(heading);
      sun_in_site[2] = std::sin(el);
    }
    double sun_in_world[3];
    rotate_back(m->site_from_world_rotation, sun_in_site, sun_in_world);
    rotate_back(m->world_from_ground_rotation, sun_in_world, sun_in_ground_);
  }
  void on_health(const lcm::ReceiveBuffer*, const std::string&, const planepose::health_t* m) {
    if (m->source_id != args_.source_id) return;
    if (m->state != last_health_) {
      std::fprintf(stderr, "sun_sensor_client: health %s: %s\n", health_name(m->state),
                   m->message.c_str());
      last_health_ = m->state;
    }
  }
  const Args& args_;
  std::mutex mu_;  // the helper is single-threaded: LCM's thread adds, the clock asks
  planepose::client::PoseBuffer buffer_;
  double sun_in_ground_[3] = {NAN, NAN, NAN};
  std::string rig_hash_;
  int last_health_ = -1;
};

int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  lcm::LCM lcm(args.url);
  if (!lcm.good()) {
    std::fprintf(stderr, "sun_sensor_client: cannot open LCM at '%s'\n",
                 args.url.empty() ? "(default)" : args.url.c_str());
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Client client(args, lcm);
  std::thread receiver([&lcm] {
    while (!g_stop.load()) lcm.handleTimeout(50);
  });

  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::printf("# utime_us status kind horizon_ms sun_x sun_y sun_z sigma_deg why\n");
  const auto period = std::chrono::duration<double>(1.0 / args.rate_hz);
  const auto start = std::chrono::steady_clock::now();
  for (long tick = 1; !g_stop.load(); ++tick) {
    const auto wake = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                  period * static_cast<double>(tick));
    if (args.duration_s > 0 && wake - start > std::chrono::duration<double>(args.duration_s)) break;
    std::this_thread::sleep_until(wake);
    // The instant this tick renders: now, plus the display's latency.
    const int64_t t = now_us() + static_cast<int64_t>(std::llround(args.lead_ms * 1000.0));
    double sun_in_body[3];
    const planepose::client::Answer a = client.at(t, sun_in_body);
    const double sigma_deg =
        std::sqrt(a.covariance[0] + a.covariance[7] + a.covariance[14]) * 180.0 / M_PI;
    std::printf("%lld %s %s %.3f %.9f %.9f %.9f %.6f %s\n", static_cast<long long>(t),
                status_name(a.status), kind_name(a.kind), a.horizon_ms, sun_in_body[0],
                sun_in_body[1], sun_in_body[2], sigma_deg, *a.why ? a.why : "-");
  }
  g_stop.store(true);
  receiver.join();
  return 0;
}

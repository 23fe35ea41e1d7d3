// planepose listen: an LCM subscriber that prints poses, rates, gaps and latency (as the
// star/sun-sensor simulator downstream would see them), and with --truth the errors against the
// simulator's ground truth.
#include <pthread.h>
#include <signal.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/config.hpp"
#include "planepose/imageio.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/record.hpp"
#include "planepose/report.hpp"

namespace planepose::app {

namespace {

int64_t monotonic_ns() {
  return clock_ns(CLOCK_MONOTONIC);
}

// What lcm_subscribe takes as a literal (it matches channel names as regular expressions).
bool plain_channel_name(const std::string& c) {
  if (c.empty()) return false;
  for (const char ch : c)
    if (!((ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') ||
          ch == '_' || ch == '-'))
      return false;
  return true;
}

// A transform of rig_t as JSON: quaternion w, x, y, z and translation, mm.
Json transform_json(const double rotation[4], const double translation_mm[3]) {
  Json t;
  t["rotation_wxyz"] = std::vector<double>(rotation, rotation + 4);
  t["translation_mm"] = std::vector<double>(translation_mm, translation_mm + 3);
  return t;
}

// The last rig_t heard (null when none came): the daemon, its frames, walls, cameras, targets.
Json rig_json(const ListenSummary& s) {
  if (s.rig_messages == 0) return Json();
  const rig_t& r = s.rig;
  Json o;
  o["messages"] = s.rig_messages;
  o["source_id"] = r.source_id;
  o["version"] = r.version;
  o["config_hash"] = r.config_hash;
  o["rate_hz"] = r.rate_hz;
  o["world_from_ground"] =
      transform_json(r.world_from_ground_rotation, r.world_from_ground_translation_mm);
  if (r.has_site) {
    o["site_from_world"] =
        transform_json(r.site_from_world_rotation, r.site_from_world_translation_mm);
    o["site_from_world"]["north_azimuth_deg"] =
        std::isfinite(r.north_azimuth_deg) ? Json(r.north_azimuth_deg) : Json();
  } else {
    o["site_from_world"] = Json();
  }
  o["walls"] = Json::array();
  for (int w = 0; w < r.num_walls; ++w) {
    Json wall = transform_json(r.world_from_wall_rotation[w], r.world_from_wall_translation_mm[w]);
    wall["id"] = r.wall_id[w];
    o["walls"].push_back(wall);
  }
  o["cameras"] = Json::array();
  for (int c = 0; c < r.num_cameras; ++c) {
    Json cam;
    cam["id"] = r.camera_id[c];
    cam["wall"] = r.camera_wall[c] >= 0 && r.camera_wall[c] < r.num_walls
                      ? Json(r.wall_id[r.camera_wall[c]])
                      : Json();
    cam["time_source"] = r.camera_time_source[c];
    o["cameras"].push_back(cam);
  }
  o["targets"] = std::vector<std::string>(r.target_id, r.target_id + r.num_targets);
  return o;
}

// The rates' errors (RateErrors): per axis, and the NEES of each (null without a covariance).
Json json_rate_errors(const RateErrors& r) {
  Json o;
  o["samples"] = r.samples;
  const auto axes = [](const std::array<double, 3>& a) {
    Json j = Json::array();
    for (double v : a) j.push_back(v);
    return j;
  };
  o["angular_rms_deg_s"] = axes(r.angular_rms_deg_s);
  o["angular_bias_deg_s"] = axes(r.angular_mean_deg_s);
  o["angular_nees"] = r.angular_nees_samples > 0 ? Json(r.angular_nees) : Json();
  o["linear_rms_mm_s"] = axes(r.linear_rms_mm_s);
  o["linear_bias_mm_s"] = axes(r.linear_mean_mm_s);
  o["linear_nees"] = r.linear_nees_samples > 0 ? Json(r.linear_nees) : Json();
  return o;
}

// The keys of docs/cli.md first, in its order, then the extras (missing poses by seq, truths
// received, poses compared, decode errors, channel, duration).
void print_json(const ListenSummary& s, bool truth, const std::string& channel, double duration_s) {
  Json o;
  o["poses"] = s.poses;
  o["ok"] = s.ok;
  o["degraded"] = s.degraded;
  o["invalid"] = s.invalid;
  o["rate_hz"] = s.rate_hz;
  o["gaps"] = s.gaps;
  o["latency_ms"]["p50"] = s.poses > 0 ? s.latency_p50_ms : NAN;
  o["latency_ms"]["p99"] = s.poses > 0 ? s.latency_p99_ms : NAN;
  o["latency_ms"]["max"] = s.poses > 0 ? s.latency_max_ms : NAN;
  // errors: null where nothing was compared (no --truth, or no OK pose met its truth).
  o["errors"] = truth && s.errors.samples > 0 ? json_error_stats(s.errors) : Json();
  o["rates"] = truth && s.rate_errors.samples > 0 ? json_rate_errors(s.rate_errors) : Json();
  // The published covariance's honesty: null without --truth or a pose with one.
  o["pose_nees"] = truth && s.pose_nees_samples > 0 ? Json(s.pose_nees) : Json();
  // What a consumer's client::PoseBuffer makes of the stream 10 ms past each OK pose.
  if (truth && s.extrapolation.samples > 0) {
    const ExtrapolationErrors& x = s.extrapolation;
    Json& e = o["extrapolation"];
    e["horizon_ms"] = x.horizon_ms;
    e["samples"] = x.samples;
    e["ok_answers"] = x.ok_answers;
    e["attitude_error_p99_deg"]["poses"] = x.pose_p99_deg;
    e["attitude_error_p99_deg"]["extrapolated"] = x.extrapolated_p99_deg;
    e["attitude_error_p99_deg"]["held"] = x.held_p99_deg;
  } else {
    o["extrapolation"] = Json();
  }
  o["truth_matched"] = s.truth_matched;
  // |pose utime - truth utime| of the matched pairs: null without --truth or a match.
  if (truth && s.truth_matched > 0) {
    o["time_error_us"]["p50"] = s.time_error_p50_us;
    o["time_error_us"]["p99"] = s.time_error_p99_us;
    o["time_error_us"]["max"] = s.time_error_max_us;
    // The poses' stated uncertainty against it: null when no pose states one.
    Json& u = o["time_error_us"]["stated_sigma"];
    if (s.time_sigma_samples > 0) {
      u["samples"] = s.time_sigma_samples;
      u["p50"] = s.time_sigma_p50_us;
      u["within_3_sigma"] = s.time_within_3_sigma;
    } else {
      u = Json();
    }
  } else {
    o["time_error_us"] = Json();
  }
  o["poses_before_truth"] = truth ? s.poses_before_truth : 0;
  o["health_messages"] = s.health_messages;
  o["rig"] = rig_json(s);
  o["missing"] = s.missing;
  o["truths"] = s.truths;
  o["error_samples"] = s.errors.samples;
  o["decode_errors"] = s.decode_errors;
  o["sources"] = s.sources;
  o["other_source_messages"] = s.other_source_messages;
  o["channel"] = channel;
  o["duration_s"] = duration_s;
  std::fputs((json_text(o) + "\n").c_str(), stdout);
  std::fflush(stdout);
}

// listen --poses-csv / --truth-csv: every pose and truth received, in the files `planepose
// report` reads (a pose's sigma columns from its covariance; empty when it has none).
class CsvTap : public ListenTap {
 public:
  void open(std::ofstream* out, std::string* path_out, const std::string& path,
            const std::string& header) {
    out->open(path, std::ios::binary | std::ios::trunc);
    if (!*out) throw UsageError("listen: cannot create " + path + ": " + std::strerror(errno));
    *path_out = path;
    *out << header << '\n';
  }
  void open_poses(const std::string& path) { open(&poses_, &poses_path_, path, pose_csv_header()); }
  void open_truth(const std::string& path) {
    open(&truth_, &truth_path_, path, truth_csv_header());
  }

  void on_pose(const pose_t& msg) override {
    if (!poses_.is_open()) return;
    from_lcm(msg, &pose_);
    const PoseRecord r = pose_record(pose_);  // sigma columns from the covariance
    // The seq of the pose CSV increases strictly (a restarted publisher starts again low).
    if (have_pose_ && r.seq <= last_seq_) {
      ++skipped_;
      return;
    }
    have_pose_ = true;
    last_seq_ = r.seq;
    poses_ << format_pose_csv_row(r) << '\n';
  }
  void on_truth(const truth_t& msg) override {
    if (!truth_.is_open()) return;
    if (have_truth_ && msg.seq <= last_truth_seq_) {
      ++skipped_;
      return;
    }
    have_truth_ = true;
    last_truth_seq_ = msg.seq;
    // utime in ns, as the pose rows' timestamp (from_lcm): the instants listen pairs by match
    // exactly in the report's time join.
    truth_ << format_truth_csv_row(msg.seq, msg.utime * 1000, ground_from_body(msg)) << '\n';
  }
  // Flushes and closes; false with `error` when a write failed (disk full).
  bool close(std::string* error) {
    for (auto [out, path] : {std::pair{&poses_, &poses_path_}, std::pair{&truth_, &truth_path_}}) {
      if (!out->is_open()) continue;
      out->close();
      if (!*out) {
        *error = "listen: writing " + *path + " failed";
        return false;
      }
      std::fprintf(stderr, "planepose listen: wrote %s\n", path->c_str());
    }
    if (skipped_ > 0)
      std::fprintf(stderr,
                   "planepose listen: %lld messages with a seq not after the previous one "
                   "left out of the CSV files\n",
                   static_cast<long long>(skipped_));
    return true;
  }

 private:
  std::ofstream poses_, truth_;
  std::string poses_path_, truth_path_;
  PoseOutput pose_;
  bool have_pose_ = false, have_truth_ = false;
  int64_t last_seq_ = 0, last_truth_seq_ = 0, skipped_ = 0;
};

void print_line(FILE* out, double t_s, const ListenInterval& i, const ListenSummary& s,
                const std::string& channel) {
  if (i.poses == 0) {
    std::fprintf(out, "listen %7.1f s: no poses on %s (%lld so far)\n", t_s, channel.c_str(),
                 static_cast<long long>(s.poses));
    std::fflush(out);
    return;
  }
  std::fprintf(out,
               "listen %7.1f s: %6.1f Hz  ok %lld degraded %lld invalid %lld  gaps %lld  "
               "latency p50 %.3f p99 %.3f ms",
               t_s, i.rate_hz, static_cast<long long>(i.ok), static_cast<long long>(i.degraded),
               static_cast<long long>(i.invalid), static_cast<long long>(i.gaps), i.latency_p50_ms,
               i.latency_p99_ms);
  const LastPose& l = s.last;
  if (l.valid) {
    std::fprintf(out, " | #%lld %s", static_cast<long long>(l.seq), lcm_status_name(l.status));
    if (l.status != pose_t::OK) std::fprintf(out, " (%s)", lcm_reason_name(l.reason));
    if (l.status == pose_t::INVALID) {
      std::fprintf(out, " no pose\n");  // its pose fields are NaN
      std::fflush(out);
      return;
    }
    std::fprintf(out, " x %.3f y %.3f z %.3f mm  a %.4f b %.4f g %.4f deg%s", l.position_mm[0],
                 l.position_mm[1], l.position_mm[2], l.euler_deg[0], l.euler_deg[1], l.euler_deg[2],
                 l.euler_singular ? " (Euler singular)" : "");
  }
  std::fprintf(out, "\n");
  std::fflush(out);
}

void print_error_row(const char* name, const ErrorVector& e) {
  std::printf("  %-6s", name);
  for (int k = 0; k < kNumErrorKeys; ++k) std::printf(" %11.5f", e[k]);
  std::printf("\n");
}

std::string quoted(const std::string& id) {
  return "'" + id + "'";
}

void print_rig(const ListenSummary& s) {
  if (s.rig_messages == 0) {
    std::printf("  rig: no rig_t heard\n");
    return;
  }
  const rig_t& r = s.rig;
  std::printf("  rig: %lld messages, last from %s: %s, config %s, %.6g Hz\n",
              static_cast<long long>(s.rig_messages),
              r.source_id.empty() ? "the daemon" : quoted(r.source_id).c_str(), r.version.c_str(),
              r.config_hash.c_str(), r.rate_hz);
  std::string cams;
  for (int c = 0; c < r.num_cameras; ++c) {
    const bool wall_ok = r.camera_wall[c] >= 0 && r.camera_wall[c] < r.num_walls;
    cams += (c ? ", " : "") + r.camera_id[c] + " (" +
            (wall_ok ? r.wall_id[r.camera_wall[c]] : std::string("?")) + ", " +
            r.camera_time_source[c] + ")";
  }
  std::string targets;
  for (int t = 0; t < r.num_targets; ++t) targets += (t ? ", " : "") + r.target_id[t];
  std::printf("    cameras %s; targets %s\n", cams.c_str(), targets.c_str());
  const double* g = r.world_from_ground_translation_mm;
  std::printf("    world_from_ground: translation [%.3f, %.3f, %.3f] mm; site frame: ", g[0], g[1],
              g[2]);
  if (!r.has_site) {
    std::printf("not surveyed (frames.site_from_world)\n");
    return;
  }
  const double* t = r.site_from_world_translation_mm;
  std::printf("site_from_world translation [%.3f, %.3f, %.3f] mm", t[0], t[1], t[2]);
  if (std::isfinite(r.north_azimuth_deg))
    std::printf(", north at %.4f deg from site +x towards +y", r.north_azimuth_deg);
  std::printf("\n");
}

void print_summary(const ListenSummary& s, bool truth, const std::string& channel,
                   double duration_s) {
  std::printf("listen: %lld poses on %s in %.1f s: %lld OK, %lld DEGRADED, %lld INVALID\n",
              static_cast<long long>(s.poses), channel.c_str(), duration_s,
              static_cast<long long>(s.ok), static_cast<long long>(s.degraded),
              static_cast<long long>(s.invalid));
  if (s.poses > 0) {
    std::printf("  rate %.3f Hz (utime span %.3f s), %lld gaps, %lld poses missing by seq\n",
                s.rate_hz, static_cast<double>(s.last_utime - s.first_utime) / 1e6,
                static_cast<long long>(s.gaps), static_cast<long long>(s.missing));
    std::printf("  latency mid-exposure to publication: p50 %.3f ms, p99 %.3f ms, max %.3f ms\n",
                s.latency_p50_ms, s.latency_p99_ms, s.latency_max_ms);
  }
  std::printf("  health: %lld messages", static_cast<long long>(s.health_messages));
  if (s.health_messages > 0)
    std::printf(", last %s%s%s", lcm_health_state_name(s.health_state),
                s.health_message.empty() ? "" : ": ", s.health_message.c_str());
  std::printf("\n");
  print_rig(s);
  if (s.decode_errors > 0)
    std::printf("  %lld messages did not decode as their channel's type\n",
                static_cast<long long>(s.decode_errors));
  // Several daemons on one channel: their seqs interleave, and every figure above mixes them.
  if (s.sources.size() + static_cast<size_t>(s.sources_beyond) > 1 || s.other_source_messages > 0) {
    std::string names;
    for (const std::string& id : s.sources) names += (names.empty() ? "" : ", ") + quoted(id);
    if (s.sources_beyond > 0) names += " and " + std::to_string(s.sources_beyond) + " more";
    std::printf("  sources heard: %s", names.c_str());
    if (s.other_source_messages > 0)
      std::printf("; %lld messages of other sources left out (--source)",
                  static_cast<long long>(s.other_source_messages));
    else
      std::printf(" (mixed above: --source ID takes one)");
    std::printf("\n");
  }
  if (!truth) return;
  std::printf(
      "  truth: %lld truths, %lld poses matched by nearest utime (%lld without a truth), %lld "
      "OK poses compared; time error p50 %.0f us, p99 %.0f us, max %.0f us\n",
      static_cast<long long>(s.truths), static_cast<long long>(s.truth_matched),
      static_cast<long long>(s.truth_unmatched), static_cast<long long>(s.errors.samples),
      s.time_error_p50_us, s.time_error_p99_us, s.time_error_max_us);
  if (s.time_sigma_samples > 0)
    std::printf(
        "  time: the poses state +-%.0f us (median, 1-sigma); %.1f %% of the errors within 3 "
        "sigma\n",
        s.time_sigma_p50_us, 100.0 * s.time_within_3_sigma);
  if (s.errors.samples == 0) return;
  std::printf("  errors (estimate - truth):\n  %-6s", "");
  for (const char* k : kErrorKeyNames) std::printf(" %11s", k);
  std::printf("\n");
  print_error_row("mean", s.errors.mean);
  print_error_row("std", s.errors.std);
  print_error_row("RMSE", s.errors.rms);
  print_error_row("max", s.errors.max);
  if (s.pose_nees_samples > 0)
    std::printf("  pose covariance: NEES %.2f over %lld poses (6 when honest)\n", s.pose_nees,
                static_cast<long long>(s.pose_nees_samples));
  const ExtrapolationErrors& x = s.extrapolation;
  if (x.samples > 0)
    std::printf(
        "  %.0f ms past each OK pose (client::PoseBuffer), attitude error p99: extrapolated "
        "%.5f deg, the pose held %.5f deg, the poses themselves %.5f deg (%lld of %lld answers "
        "OK)\n",
        x.horizon_ms, x.extrapolated_p99_deg, x.held_p99_deg, x.pose_p99_deg,
        static_cast<long long>(x.ok_answers), static_cast<long long>(x.samples));
  const RateErrors& r = s.rate_errors;
  if (r.samples == 0) return;
  std::printf(
      "  rates (estimate - truth), %lld poses:\n"
      "    angular (body x y z): RMS %.4f %.4f %.4f deg/s, mean %+.4f %+.4f %+.4f deg/s, NEES "
      "%.2f (3 when honest)\n"
      "    linear (ground x y z): RMS %.3f %.3f %.3f mm/s, mean %+.3f %+.3f %+.3f mm/s, NEES "
      "%.2f\n",
      static_cast<long long>(r.samples), r.angular_rms_deg_s[0], r.angular_rms_deg_s[1],
      r.angular_rms_deg_s[2], r.angular_mean_deg_s[0], r.angular_mean_deg_s[1],
      r.angular_mean_deg_s[2], r.angular_nees, r.linear_rms_mm_s[0], r.linear_rms_mm_s[1],
      r.linear_rms_mm_s[2], r.linear_mean_mm_s[0], r.linear_mean_mm_s[1], r.linear_mean_mm_s[2],
      r.linear_nees);
}

}  // namespace

int cmd_listen(int argc, char** argv) {
  // Signals are taken synchronously here (sigtimedwait): block them before the listener's
  // thread exists so that it inherits the mask.
  const sigset_t stop_signals = block_stop_signals();

  ArgParser args(
      "listen",
      "planepose listen [--config FILE] [--channel C] [--truth] [--duration S] [--json] "
      "[--quiet] [--source ID] [--poses-csv FILE] [--truth-csv FILE]",
      "Subscribes to the pose channel over LCM and prints, once a second, the rate, the poses\n"
      "OK / DEGRADED / INVALID, the gaps (a seq jump, or a utime step above 1.5 median\n"
      "periods), the latency from mid-exposure to publication (p50, p99) and the last pose\n"
      "(x y z mm, pitch alpha, yaw beta, roll gamma deg); at the end a summary. With --truth it\n"
      "also subscribes to the truth channel (planepose sim), pairs each pose with the truth of\n"
      "the same utime and reports the errors of the OK poses (mean, std, RMSE, max of alpha,\n"
      "beta, gamma in deg and x, y, z in mm; the keys of montecarlo --json). --json prints one\n"
      "JSON object on stdout at the end (the per-second lines go to stderr). Runs until\n"
      "--duration or SIGINT/SIGTERM. The LCM URL and channels come from --config's lcm\n"
      "section, else the defaults (udpm://239.255.76.67:7667?ttl=0, PLANEPOSE_*).\n"
      "--poses-csv and --truth-csv write what arrives as the pose CSV and truth.csv that\n"
      "`planepose report` reads (--truth-csv implies --truth). Where several daemons share the\n"
      "network, --source ID takes only the poses, health and rig messages of the one whose\n"
      "lcm.source_id is ID; the summary names every source heard.");
  add_config_option(args, Need::kOptional);  // its lcm section
  args.option("channel", "C", "pose channel (default: lcm.pose_channel, PLANEPOSE_POSE)");
  args.flag("truth", "pair the poses with the truth channel's truth_t and report the errors");
  args.option("duration", "S", "seconds to listen (default: until SIGINT/SIGTERM)");
  args.flag("json", "print one JSON object on stdout at the end");
  args.flag("quiet", "no per-second lines");
  args.option("source", "ID",
              "only the poses and health of this source_id (lcm.source_id; \"\" for none)");
  args.option("poses-csv", "FILE", "write every pose received to FILE (pose CSV, docs/formats.md)");
  args.option("truth-csv", "FILE", "write every truth received to FILE (truth.csv format)");
  if (!args.parse(argc, argv, 1)) return kExitOk;

  LcmOptions lcm;
  if (args.has("config")) lcm = load_config(args.get("config")).lcm;
  std::string channel = lcm.pose_channel;
  if (args.has("channel")) {
    channel = args.get("channel");
    if (!plain_channel_name(channel))
      throw UsageError(
          "listen: --channel expects a channel name (letters, digits, _ and -), got '" + channel +
          "'");
  }
  const bool truth = args.has("truth") || args.has("truth-csv");
  if (channel == lcm.health_channel || channel == lcm.rig_channel ||
      (truth && channel == lcm.truth_channel))
    throw UsageError("listen: --channel " + channel + " is the " +
                     (channel == lcm.health_channel ? "health"
                      : channel == lcm.rig_channel  ? "rig"
                                                    : "truth") +
                     " channel, not a pose channel");
  double duration_s = 0.0;
  if (args.has("duration")) {
    duration_s = args.get_double("duration");
    if (!(duration_s > 0.0) || !std::isfinite(duration_s))
      throw UsageError("listen: --duration expects a number of seconds > 0, got " +
                       args.get("duration"));
  }
  const bool json = args.has("json");
  const bool quiet = args.has("quiet");
  FILE* lines = json ? stderr : stdout;

  CsvTap csv;
  if (args.has("poses-csv")) csv.open_poses(args.get("poses-csv"));
  if (args.has("truth-csv")) csv.open_truth(args.get("truth-csv"));
  ListenOptions listen_options;
  if (args.has("source")) {
    listen_options.by_source = true;
    listen_options.source = args.get("source");
  }
  PoseListener listener(lcm, channel, truth, listen_options);
  listener.set_tap(&csv);
  listener.start();
  std::fprintf(stderr, "planepose listen: %s on %s%s%s\n", channel.c_str(), lcm.url.c_str(),
               truth ? ", truth on " : "", truth ? lcm.truth_channel.c_str() : "");

  const int64_t start = monotonic_ns();
  const int64_t end = duration_s > 0.0 ? start + std::llround(duration_s * 1e9) : INT64_MAX;
  int64_t next_line = start + 1'000'000'000;
  std::string stopped_by = "--duration";
  for (;;) {
    const int64_t now = monotonic_ns();
    if (now >= end) break;
    if (const char* sig = wait_for_stop_signal(stop_signals, std::min(next_line, end) - now)) {
      stopped_by = sig;
      break;
    }
    const int64_t t = monotonic_ns();
    if (t >= next_line) {
      const ListenInterval i = listener.take_interval();
      if (!quiet)
        print_line(lines, static_cast<double>(t - start) / 1e9, i, listener.summary(), channel);
      while (next_line <= t) next_line += 1'000'000'000;
    }
  }
  listener.stop();
  std::string csv_error;
  const bool csv_ok = csv.close(&csv_error);
  const double elapsed_s = static_cast<double>(monotonic_ns() - start) / 1e9;
  const ListenSummary s = listener.summary();
  if (!quiet)
    std::fprintf(stderr, "planepose listen: stopped by %s after %.1f s\n", stopped_by.c_str(),
                 elapsed_s);
  if (json)
    print_json(s, truth, channel, elapsed_s);
  else
    print_summary(s, truth, channel, elapsed_s);
  if (!csv_ok) {
    std::fprintf(stderr, "planepose %s\n", csv_error.c_str());
    return kExitRuntime;
  }
  return kExitOk;
}

}  // namespace planepose::app

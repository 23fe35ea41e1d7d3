// planepose export: a recording as an image folder (docs/formats.md): PNG per frame, frames.csv,
// and truth.csv when the recording holds the simulator's truth, for tools that do not read LCM
// logs.
#include <cmath>
#include <iostream>

#include "cli.hpp"
#include "commands.hpp"
#include "daemon.hpp"
#include "planepose/config.hpp"
#include "planepose/imageio.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/record.hpp"

namespace planepose::app {

int cmd_export(int argc, char** argv) {
  ArgParser args("export",
                 "planepose export --replay PATH --out DIR [--config FILE] [--all-frames]",
                 "Writes the frames of a recording (a file or a folder of rotated files) into an\n"
                 "image folder: DIR/CAMERA/NNNNNN.png (8- or 16-bit as recorded), frames.csv\n"
                 "(seq,camera,timestamp_ns,file; seq counts frame periods from the first frame)\n"
                 "and truth.csv when the recording holds truth. Frames the live run took into no\n"
                 "pose (late for their instant, before every camera streamed, after the stop)\n"
                 "are left out, so that the folder replays to the live run's poses; --all-frames\n"
                 "writes them too. Damaged events are skipped with their file and byte offset;\n"
                 "the exit code is then 2.");
  args.required("replay", "PATH", "the recording");
  args.required("out", "DIR", "the image folder to write (created)");
  args.option("config", "FILE",
              "configuration for the frame period and channel names (default: the recording's)");
  args.flag("all-frames", "also the frames the live run took into no pose");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  const std::string path = args.get("replay");

  Config config;
  try {
    if (args.has("config")) {
      config = load_config(args.get("config"));
    } else if (const std::string yaml = ReplaySource::recorded_config(path); !yaml.empty()) {
      config = parse_config(yaml, path + " (recorded configuration)");
    } else {
      throw UsageError("export: " + path + " holds no configuration; give --config FILE");
    }
  } catch (const RecordError& e) {
    throw UsageError(std::string("export: --replay: ") + e.what());
  }

  std::unique_ptr<RecordingReader> reader;
  try {
    reader = std::make_unique<RecordingReader>(path, recorded_channels(config.lcm));
  } catch (const RecordError& e) {
    throw UsageError(std::string("export: --replay: ") + e.what());
  }
  ImageFolderWriter out(args.get("out"), true);
  const int64_t period = config.pipeline.frame_period_ns;
  bool have_first = false;
  int64_t first = 0, frames = 0, truths = 0, unused = 0;
  const bool all_frames = args.has("all-frames");
  truth_t truth{};
  size_t reported = 0;
  for (RecordingReader::Item item; (item = reader->next()) != RecordingReader::Item::kEnd;) {
    for (; reported < reader->problems().size(); ++reported)
      log_line(kWarning, "export: " + reader->problems()[reported].message());
    if (item == RecordingReader::Item::kMessage &&
        reader->event().channel == config.lcm.truth_channel) {
      const LogEventView& ev = reader->event();
      if (truth.decode(ev.data, 0, static_cast<int>(ev.size)) != static_cast<int>(ev.size)) {
        log_line(kWarning, "export: " + reader->file() + ": byte " + std::to_string(ev.offset) +
                               ": a truth event that does not decode as truth_t; skipped");
        continue;
      }
      out.add_truth(truth.seq, truth.timestamp_ns, ground_from_body(truth));
      ++truths;
      continue;
    }
    if (item != RecordingReader::Item::kFrame) continue;
    const frame_t& f = reader->frame();
    if (f.instant_cameras == 0 && !all_frames) {
      ++unused;
      continue;
    }
    if (!have_first) {
      have_first = true;
      first = f.timestamp_ns;
    }
    const int64_t seq =
        std::llround(static_cast<double>(f.timestamp_ns - first) / static_cast<double>(period));
    ImageView view;
    view.data = const_cast<uint8_t*>(f.data.data());
    view.width = f.width;
    view.height = f.height;
    view.stride = f.stride;
    view.format = f.pixel_format == frame_t::MONO16 ? PixelFormat::kMono16 : PixelFormat::kMono8;
    if (!view.valid() || static_cast<int64_t>(f.stride) * f.height != f.data_size) {
      log_line(kWarning, "export: " + reader->file() + ": byte " +
                             std::to_string(reader->event().offset) + ": a frame of " +
                             std::to_string(f.width) + " x " + std::to_string(f.height) +
                             " that does not fit its data; skipped");
      continue;
    }
    char file[160];
    std::snprintf(file, sizeof file, "%s/%06lld.png", f.camera_id.c_str(),
                  static_cast<long long>(seq));
    out.add_frame(seq, f.camera_id, f.timestamp_ns, file, view);
    ++frames;
  }
  out.close();
  const std::vector<ReplayProblem>& problems = reader->problems();
  for (; reported < problems.size(); ++reported)
    log_line(kWarning, "export: " + problems[reported].message());
  std::cerr << "export: " << frames << " frames" << (truths ? " and " : "")
            << (truths ? std::to_string(truths) + " truth rows" : std::string()) << " into "
            << args.get("out") << "\n";
  if (unused > 0)
    std::cerr << "export: " << unused
              << " frames the live run took into no pose were left out (--all-frames writes "
                 "them)\n";
  if (!problems.empty()) {
    std::cerr << "export: skipped " << problem_summary(problems)
              << "; everything else was exported\n";
    return kExitUsage;
  }
  return kExitOk;
}

}  // namespace planepose::app

// planepose report: the statistics against hand-computed values, the joins, the files written
// (complete PNGs of the right size), and exit code 2 with a clear message for bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "planepose/imageio.hpp"
#include "planepose/report.hpp"
#include "support/json.hpp"
#include "support/run_binary.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr int64_t kPeriodNs = 10'000'000;  // 100 Hz

TruthRecord truth_at(int64_t seq, int64_t t_ns, double pitch_deg, double x_mm) {
  TruthRecord t;
  t.seq = seq;
  t.timestamp_ns = t_ns;
  t.ground_from_body.rotation = rotation_from_euler({deg_to_rad(pitch_deg), 0.0, 0.0, false});
  t.ground_from_body.translation = Vec3(x_mm, 2.0, -1.0);
  return t;
}

// A pose off its truth by (d_pitch_deg, dx_mm), the other keys exact.
PoseRecord pose_off(const TruthRecord& t, double d_pitch_deg, double dx_mm,
                    PoseStatus status = PoseStatus::kOk) {
  PoseRecord p;
  p.seq = t.seq;
  p.timestamp_ns = t.timestamp_ns;
  const Euler e = euler_from_rotation(t.ground_from_body.rotation);
  p.ground_from_body.rotation =
      rotation_from_euler({e.pitch + deg_to_rad(d_pitch_deg), e.yaw, e.roll, false});
  p.ground_from_body.translation = t.ground_from_body.translation + Vec3(dx_mm, 0, 0);
  p.status = status;
  p.rms_px = 0.1;
  p.spots_used = 16;
  return p;
}

struct Recorded {
  std::vector<PoseRecord> poses;
  std::vector<TruthRecord> truth;
};

// Four OK poses with x errors 1, -1, 2, 4 mm and pitch errors 0.01, 0.03, -0.02, 0 deg, one
// DEGRADED pose 100 mm off (not in the statistics), one INVALID pose.
Recorded hand_run() {
  Recorded r;
  const double dx[] = {1.0, -1.0, 2.0, 4.0};
  const double da[] = {0.01, 0.03, -0.02, 0.0};
  for (int i = 0; i < 6; ++i)
    r.truth.push_back(truth_at(i, 1'000'000'000 + i * kPeriodNs, 5.0 * i, 100.0 * i));
  for (int i = 0; i < 4; ++i)
    r.poses.push_back(pose_off(r.truth[static_cast<size_t>(i)], da[i], dx[i]));
  r.poses.push_back(pose_off(r.truth[4], 0.0, 100.0, PoseStatus::kDegraded));
  PoseRecord invalid;
  invalid.seq = 5;
  invalid.timestamp_ns = r.truth[5].timestamp_ns;
  invalid.status = PoseStatus::kInvalid;
  invalid.reason = "too-few-spots";
  r.poses.push_back(invalid);
  return r;
}

TEST(ReportStats, MatchHandComputedValues) {
  const Recorded r = hand_run();
  const ReportSummary s = summarize_report(r.poses, r.truth, ReportOptions{});
  EXPECT_EQ(s.poses, 6);
  EXPECT_EQ(s.ok, 4);
  EXPECT_EQ(s.degraded, 1);
  EXPECT_EQ(s.invalid, 1);
  EXPECT_EQ(s.truths, 6);
  EXPECT_EQ(s.join.used, ReportJoin::kSeq);
  EXPECT_EQ(s.join.pairs.size(), 6u);
  EXPECT_EQ(s.join.unmatched_poses, 0);
  EXPECT_EQ(s.errors.samples, 4);
  // x: mean 1.5, RMS sqrt(22 / 4), sample std sqrt(13 / 3), max |e| 4.
  EXPECT_NEAR(s.errors.mean[kXmm], 1.5, 1e-9);
  EXPECT_NEAR(s.errors.rms[kXmm], std::sqrt(5.5), 1e-9);
  EXPECT_NEAR(s.errors.std[kXmm], std::sqrt(13.0 / 3.0), 1e-9);
  EXPECT_NEAR(s.errors.max[kXmm], 4.0, 1e-9);
  // pitch: mean 0.005, RMS sqrt(0.0014 / 4), std sqrt((0.005^2 + 0.025^2 + 0.025^2 + 0.005^2) / 3).
  EXPECT_NEAR(s.errors.mean[kAlphaDeg], 0.005, 1e-9);
  EXPECT_NEAR(s.errors.rms[kAlphaDeg], std::sqrt(0.0014 / 4.0), 1e-9);
  EXPECT_NEAR(s.errors.std[kAlphaDeg], std::sqrt(0.0013 / 3.0), 1e-9);
  EXPECT_NEAR(s.errors.max[kAlphaDeg], 0.03, 1e-9);
  for (int k : {kBetaDeg, kGammaDeg, kYmm, kZmm}) EXPECT_NEAR(s.errors.max[k], 0.0, 1e-9);
  EXPECT_EQ(s.sigma_samples, 0);
  EXPECT_NEAR(s.duration_s, 0.05, 1e-12);
}

TEST(ReportStats, FractionInsideThreeSigma) {
  Recorded r = hand_run();
  // sigma_x 1 mm: |1|, |-1|, |2| are inside 3 mm, |4| is not. Pitch without sigma.
  for (int i = 0; i < 4; ++i) r.poses[static_cast<size_t>(i)].sigma[kXmm] = 1.0;
  const ReportSummary s = summarize_report(r.poses, r.truth, ReportOptions{});
  EXPECT_EQ(s.sigma_samples, 4);
  EXPECT_DOUBLE_EQ(s.within_3sigma[kXmm], 0.75);
  EXPECT_DOUBLE_EQ(s.within_3sigma[kAlphaDeg], 0.0);  // no sigma: no fraction
}

TEST(ReportJoin, BySeqWhenTheSeqsAgreeInTimeElseByTimestamp) {
  Recorded r = hand_run();
  // The truth of another program: its own seq numbers, the same instants (as listen writes).
  for (TruthRecord& t : r.truth) t.seq += 1000;
  PoseTruthJoin j = join_poses_truth(r.poses, r.truth, ReportOptions{});
  EXPECT_EQ(j.used, ReportJoin::kTime);
  ASSERT_EQ(j.pairs.size(), 6u);
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(j.pairs[i], std::make_pair(i, i));

  // Same seqs but the truth 3 ms later: auto does not trust the seqs, and the time join finds
  // nothing within 1 ms.
  Recorded late = hand_run();
  for (TruthRecord& t : late.truth) t.timestamp_ns += 3'000'000;
  EXPECT_THROW(join_poses_truth(late.poses, late.truth, ReportOptions{}), ReportInputError);
  ReportOptions seq;
  seq.join = ReportJoin::kSeq;  // asked for: the seqs are taken as they are
  EXPECT_EQ(join_poses_truth(late.poses, late.truth, seq).pairs.size(), 6u);
  ReportOptions wide;
  wide.tolerance_ns = 4'000'000;
  const PoseTruthJoin w = join_poses_truth(late.poses, late.truth, wide);
  EXPECT_EQ(w.used, ReportJoin::kSeq);  // the seqs agree within 4 ms
  EXPECT_EQ(w.pairs.size(), 6u);
}

TEST(ReportJoin, NearestWithinTheToleranceAndTheCounts) {
  Recorded r = hand_run();
  for (TruthRecord& t : r.truth) t.seq += 7;  // force the time join
  r.poses[1].timestamp_ns += 400'000;         // 0.4 ms off: still its truth
  r.poses[2].timestamp_ns += 2'000'000;       // 2 ms off: none within 1 ms
  // Truth before and after the run, and one inside it that no pose has.
  r.truth.insert(r.truth.begin(), truth_at(0, 1'000'000'000 - 5 * kPeriodNs, 0, 0));
  r.truth.push_back(truth_at(100, 1'000'000'000 + 9 * kPeriodNs, 0, 0));
  r.poses.pop_back();  // the INVALID pose at instant 5: its truth is now missing a pose
  const PoseTruthJoin j = join_poses_truth(r.poses, r.truth, ReportOptions{});
  EXPECT_EQ(j.used, ReportJoin::kTime);
  EXPECT_EQ(j.pairs.size(), 4u);
  EXPECT_EQ(j.unmatched_poses, 1);
  EXPECT_EQ(j.missing_poses, 1);  // instant 2's truth (its pose is 2 ms off)
  EXPECT_EQ(j.truth_outside, 3);  // before, instant 5 (after the last pose), after
}

TEST(ReportJoin, NoOverlapSaysWhatEachFileSpans) {
  Recorded r = hand_run();
  for (TruthRecord& t : r.truth) {
    t.seq += 50;
    t.timestamp_ns += 60'000'000'000;
  }
  try {
    join_poses_truth(r.poses, r.truth, ReportOptions{});
    FAIL() << "no exception";
  } catch (const ReportInputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no pose matches a truth by seq or by timestamp within 1 ms"));
    EXPECT_THAT(e.what(), HasSubstr("poses seq 0..5 at [1.000000, 1.050000] s"));
    EXPECT_THAT(e.what(), HasSubstr("truth seq 50..55 at [61.000000, 61.050000] s"));
  }
}

TEST(ReportPng, SizeOfACompletePngOnly) {
  const fs::path dir = testing::scratch_dir() / "png";
  fs::create_directories(dir);
  const std::string png = (dir / "a.png").string();
  ASSERT_TRUE(cv::imwrite(png, cv::Mat(37, 53, CV_8UC3, cv::Scalar(1, 2, 3))));
  EXPECT_EQ(png_size(png), std::make_pair(53, 37));
  std::string bytes = testing::slurp(png);
  std::ofstream((dir / "cut.png").string(), std::ios::binary) << bytes.substr(0, bytes.size() - 5);
  EXPECT_FALSE(png_size((dir / "cut.png").string()));
  std::ofstream((dir / "text.png").string())
      << "not a png at all, but long enough to be read as one";
  EXPECT_FALSE(png_size((dir / "text.png").string()));
  EXPECT_FALSE(png_size((dir / "missing.png").string()));
}

TEST(ReportScript, QuotesTitlesAndFallsBackToPlainPng) {
  PlotFigure f;
  f.png = "f.png";
  f.caption = "it's Fig. 9";
  f.panels.push_back({"α_1", "x [px]", "y [deg]", {{"d.dat", "1:2", "MC", "points"}}, "", false});
  const std::string s = gnuplot_script({f});
  EXPECT_THAT(s, HasSubstr("title 'it''s Fig. 9'"));
  EXPECT_THAT(s, HasSubstr("set terminal pngcairo size 1200,900 noenhanced"));
  EXPECT_THAT(s, HasSubstr("set terminal png size 1200,900 noenhanced"));
  EXPECT_THAT(s, HasSubstr("plot 'd.dat' using 1:2 with points title 'MC'"));
}

// --- the report's files ---

fs::path fresh_dir(const std::string& name) {
  const fs::path d = testing::scratch_dir() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A longer run for the figures: 300 poses with sigmas, a few DEGRADED.
Recorded long_run() {
  Recorded r;
  for (int i = 0; i < 300; ++i) {
    const double t = i * 0.01;
    r.truth.push_back(truth_at(i, 5'000'000'000 + i * kPeriodNs, 10 * std::sin(0.2 * M_PI * t), 0));
    PoseRecord p = pose_off(r.truth.back(), 0.01 * std::sin(1.7 * i), 0.5 * std::cos(2.3 * i),
                            i % 50 == 7 ? PoseStatus::kDegraded : PoseStatus::kOk);
    p.sigma = {0.01, 0.01, 0.01, 0.4, 0.4, 0.4};
    r.poses.push_back(p);
  }
  return r;
}

void write_csvs(const Recorded& r, const fs::path& dir) {
  std::ofstream poses(dir / "poses.csv");
  poses << pose_csv_header() << "\n";
  for (const PoseRecord& p : r.poses) poses << format_pose_csv_row(p) << "\n";
  std::ofstream truth(dir / "truth.csv");
  truth << truth_csv_header() << "\n";
  for (const TruthRecord& t : r.truth)
    truth << format_truth_csv_row(t.seq, t.timestamp_ns, t.ground_from_body) << "\n";
}

TEST(ReportFiles, TablesIndexAndCompletePngs) {
  const fs::path dir = fresh_dir("pp_report");
  const Recorded r = long_run();
  const ReportSummary s = write_report(r.poses, r.truth, ReportOptions{}, dir.string(), "test");
  EXPECT_EQ(s.errors.samples, 294);
  EXPECT_EQ(s.sigma_samples, 294);

  // summary.csv: the Table-4 rows, numbers that read back to the summary's.
  std::ifstream csv(dir / "summary.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "statistic,alpha_deg,beta_deg,gamma_deg,x_mm,y_mm,z_mm");
  std::vector<std::string> names;
  while (std::getline(csv, line)) {
    names.push_back(line.substr(0, line.find(',')));
    if (names.back() == "rmse") {
      const double x = std::stod(line.substr(
          line.find(',', line.find(',', line.find(',', line.find(',') + 1) + 1) + 1) + 1));
      EXPECT_NEAR(x, s.errors.rms[kXmm], 1e-9 * s.errors.rms[kXmm]);
    }
  }
  EXPECT_EQ(names, (std::vector<std::string>{"mean", "std", "rmse", "max", "within_3sigma"}));

  const testing::Json j = testing::parse_json(testing::slurp(dir / "summary.json"));
  EXPECT_TRUE(j.at("poses").is_number_integer());  // counts stay integers
  EXPECT_EQ(j.at("poses").get<int64_t>(), 300);
  EXPECT_EQ(j.at("degraded").get<int64_t>(), 6);
  EXPECT_EQ(j.at("join").get<std::string>(), "seq");
  EXPECT_NEAR(j.at("errors").at("rms").at("x_mm").get<double>(), s.errors.rms[kXmm], 1e-6);
  EXPECT_EQ(j.at("within_3sigma").at("x_mm").get<double>(), 1.0);  // |e| <= 0.5 < 1.2 mm
  EXPECT_THAT(testing::slurp(dir / "counts.csv"), HasSubstr("\ndegraded,6\n"));

  const std::string index = testing::slurp(dir / "index.html");
  const std::pair<const char*, std::pair<int, int>> pngs[] = {{"attitude.png", {1200, 1000}},
                                                              {"position.png", {1200, 1000}},
                                                              {"attitude_error.png", {1200, 1000}},
                                                              {"position_error.png", {1200, 1000}},
                                                              {"histograms.png", {1500, 900}}};
  for (const auto& [name, size] : pngs) {
    const std::string path = (dir / name).string();
    EXPECT_EQ(png_size(path), size) << name;
    const cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);  // decodes the whole file
    ASSERT_FALSE(img.empty()) << name;
    EXPECT_EQ(img.cols, size.first) << name;
    EXPECT_EQ(img.rows, size.second) << name;
    EXPECT_THAT(index, HasSubstr(std::string("<img src=\"") + name + "\"")) << name;
  }
  EXPECT_THAT(index, HasSubstr("as paper Fig. 15"));
  EXPECT_TRUE(fs::exists(dir / "report.gp"));
}

// JSON has no NaN or infinity: a value that is not finite is written as null, the rest stays.
TEST(ReportJson, NonFiniteValuesAreNull) {
  ReportSummary s;
  s.poses = 3;
  s.errors.samples = 2;
  s.errors.max[kXmm] = std::numeric_limits<double>::infinity();
  s.errors.rms[kXmm] = std::nan("");
  s.errors.mean[kXmm] = 0.25;
  s.sigma_samples = 1;
  s.within_3sigma[kXmm] = -std::numeric_limits<double>::infinity();
  s.duration_s = std::nan("");
  const std::string text = json_text(report_json(s));
  EXPECT_THAT(text, Not(HasSubstr("nan")));
  EXPECT_THAT(text, Not(HasSubstr("inf")));
  const testing::Json j = testing::parse_json(text);
  EXPECT_TRUE(j.at("duration_s").is_null());
  EXPECT_TRUE(j.at("errors").at("max").at("x_mm").is_null());
  EXPECT_TRUE(j.at("errors").at("rms").at("x_mm").is_null());
  EXPECT_TRUE(j.at("within_3sigma").at("x_mm").is_null());
  EXPECT_EQ(j.at("errors").at("mean").at("x_mm").get<double>(), 0.25);
  EXPECT_EQ(j.at("poses").get<int64_t>(), 3);
}

// --- the command ---

TEST(ReportCli, WritesTheReportAndPrintsWhere) {
  const fs::path dir = fresh_dir("pp_report_cli");
  write_csvs(long_run(), dir);
  const auto o =
      testing::run_planepose("report --poses " + (dir / "poses.csv").string() + " --truth " +
                             (dir / "truth.csv").string() + " --out " + (dir / "out").string());
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_THAT(o.out, HasSubstr((dir / "out" / "index.html").string()));
  EXPECT_EQ(png_size((dir / "out" / "histograms.png").string()), std::make_pair(1500, 900));

  // --json: summary.json's object, alone on stdout.
  const auto j = testing::run_planepose(
      "report --json --no-plots --poses " + (dir / "poses.csv").string() + " --truth " +
      (dir / "truth.csv").string() + " --out " + (dir / "out2").string());
  EXPECT_EQ(j.code, 0) << j.err;
  EXPECT_EQ(j.out, testing::slurp(dir / "out2" / "summary.json"));
  const testing::Json doc = testing::parse_json(j.out);
  EXPECT_EQ(doc.at("compared").get<int64_t>(), 294);
  EXPECT_FALSE(fs::exists(dir / "out2" / "attitude.png"));
}

TEST(ReportCli, BadInputExitsTwoWithFileAndLine) {
  const fs::path dir = fresh_dir("pp_report_bad");
  const Recorded r = long_run();
  write_csvs(r, dir);
  const std::string poses = (dir / "poses.csv").string(), truth = (dir / "truth.csv").string();
  const std::string out = " --out " + (dir / "out").string();

  // A bad number on line 4 of the pose CSV.
  {
    std::ofstream bad(dir / "bad.csv");
    bad << pose_csv_header() << "\n"
        << format_pose_csv_row(r.poses[0]) << "\n"
        << format_pose_csv_row(r.poses[1]) << "\n"
        << "2,5020000000,x,0,0,1,0,0,0,0,0,0,0.1,16,OK,none,,,,,,\n";
  }
  auto o = testing::run_planepose("report --poses " + (dir / "bad.csv").string() + " --truth " +
                                  truth + out);
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr((dir / "bad.csv").string() + ":4:"));
  EXPECT_THAT(o.err, HasSubstr("column x_mm: expected a number, found 'x'"));

  // Poses and truth swapped: the header says which file is which.
  o = testing::run_planepose("report --poses " + truth + " --truth " + poses + out);
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr(truth + ":1:"));

  // No common instant.
  {
    std::ofstream far(dir / "far.csv");
    far << truth_csv_header() << "\n"
        << format_truth_csv_row(900, 99'000'000'000, r.truth[0].ground_from_body) << "\n";
  }
  o = testing::run_planepose("report --poses " + poses + " --truth " + (dir / "far.csv").string() +
                             out);
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr("no pose matches a truth"));

  // No gnuplot on PATH: the package to install; --no-plots still writes the tables.
  o = testing::run_planepose("report --poses " + poses + " --truth " + truth + out,
                             "PATH=" + dir.string());
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr("install the Debian package gnuplot-nox"));
  o = testing::run_planepose("report --no-plots --poses " + poses + " --truth " + truth + out,
                             "PATH=" + dir.string());
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_TRUE(fs::exists(dir / "out" / "summary.csv"));

  o = testing::run_planepose("report --poses " + poses + " --truth " + truth + out +
                             " --join nearest");
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr("--join expects auto, seq or time"));
  o = testing::run_planepose("report --poses " + poses + out);
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr("--truth is required"));
}

}  // namespace
}  // namespace planepose

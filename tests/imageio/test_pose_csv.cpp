// Pose CSV (docs/formats.md): exact round trips (the determinism checks compare files byte for
// byte), INVALID rows and missing sigmas, and strict parsing with the line and column named.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "planepose/imageio.hpp"

namespace planepose {
namespace {

PoseRecord sample(int64_t seq, PoseStatus status) {
  PoseRecord p;
  p.seq = seq;
  p.timestamp_ns = 1'700'000'000'000'000'000 + seq * 10'000'000;
  p.ground_from_body.rotation =
      rotation_from_euler({deg_to_rad(1.234567), deg_to_rad(-0.3), deg_to_rad(0.1 / 3.0)});
  p.ground_from_body.translation = Vec3(12.345678901234, -0.1, 1.0 / 3.0);
  p.rms_px = 0.0321;
  p.spots_used = 16;
  p.status = status;
  p.reason = status == PoseStatus::kOk ? "none" : "camera-missing";
  if (status == PoseStatus::kOk) p.sigma = {0.001, 0.002, 0.003, 0.04, 0.05, 0.06};
  return p;
}

TEST(PoseCsv, RoundTripIsExact) {
  std::string text = pose_csv_header() + "\n";
  const PoseRecord a = sample(3, PoseStatus::kOk), b = sample(4, PoseStatus::kDegraded),
                   c = sample(7, PoseStatus::kInvalid);
  for (const PoseRecord& p : {a, b, c}) text += format_pose_csv_row(p) + "\n";
  const std::vector<PoseRecord> back = parse_pose_csv(text, "poses.csv");
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[0].seq, 3);
  EXPECT_EQ(back[0].timestamp_ns, a.timestamp_ns);
  EXPECT_EQ(back[0].status, PoseStatus::kOk);
  // Shortest round-trip formatting: the quaternion and position read back to the same doubles.
  EXPECT_EQ(back[0].ground_from_body.translation, a.ground_from_body.translation);
  EXPECT_NEAR((back[0].ground_from_body.rotation - a.ground_from_body.rotation).norm(), 0, 1e-15);
  EXPECT_EQ(back[0].sigma[5], 0.06);
  EXPECT_EQ(back[1].reason, "camera-missing");
  EXPECT_TRUE(std::isnan(back[1].sigma[0]));
  EXPECT_EQ(back[2].status, PoseStatus::kInvalid);
  // The same pose formats to the same bytes (the rotation is held as a matrix, so a re-read
  // pose agrees to rounding, not bit for bit).
  EXPECT_EQ(format_pose_csv_row(a), format_pose_csv_row(sample(3, PoseStatus::kOk)));
  EXPECT_NEAR(
      (back[1].ground_from_body.quaternion().coeffs() - b.ground_from_body.quaternion().coeffs())
          .norm(),
      0, 1e-15);
}

TEST(PoseCsv, BadRowsNameTheLineAndColumn) {
  const std::string head = pose_csv_header() + "\n";
  std::string row = format_pose_csv_row(sample(1, PoseStatus::kOk));
  auto expect_error = [&](const std::string& text, const std::string& part) {
    try {
      parse_pose_csv(text, "p.csv");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const ImageIoError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error("seq,timestamp_ns\n", "expected the header");
  std::string bad_status = row;
  bad_status.replace(bad_status.find(",OK,"), 4, ",GOOD,");
  expect_error(head + bad_status + "\n", "p.csv:2");
  expect_error(head + bad_status + "\n", "column status");
  std::string bad_x = row;
  bad_x.replace(bad_x.find(',', bad_x.find(',') + 1) + 1, 1, "x");
  expect_error(head + bad_x + "\n", "column x_mm");
  expect_error(head + row + "\n" + row + "\n", "p.csv:3");  // seq not increasing
  expect_error(head + "1,2,3\n", "expected 22 columns");
}

}  // namespace
}  // namespace planepose

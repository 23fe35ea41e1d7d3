// LcmPublisher: the pipeline's poses, spots and health on LCM, without allocation per pose.
#include <time.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "lcmio_internal.hpp"
#include "planepose/lcmio.hpp"

namespace planepose {

namespace lcmio_detail {

lcm_t* create_lcm(const std::string& url, const char* who) {
  lcm_t* lcm = lcm_create(url.c_str());
  if (lcm != nullptr) return lcm;
  std::string msg = std::string(who) + ": cannot create LCM for '" + url + "'";
  if (url.rfind("udpm://", 0) == 0 || url.empty())
    msg +=
        ": LCM requires a valid multicast route (its own diagnosis is on stderr); on a machine "
        "without one: ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo, or run in "
        "a private network namespace (docs/network.md)";
  else
    msg += ": unknown LCM provider or bad URL (expected e.g. udpm://239.255.76.67:7667?ttl=0)";
  throw std::runtime_error(msg);
}

}  // namespace lcmio_detail

namespace {

// A message type's encoded size with every string at its longest: the buffer size that never
// needs to grow.
template <class Msg>
void reserve_for(const Msg& m, std::vector<uint8_t>* buf) {
  const size_t n = static_cast<size_t>(m.getEncodedSize());
  if (buf->size() < n) buf->resize(n);
}

}  // namespace

struct LcmPublisher::Impl {
  lcm_t* lcm = nullptr;
  LcmOptions options;
  Rig rig;
  pose_t pose_msg{};
  std::vector<spots_t> spots_msgs;  // one per camera, camera_id set once
  std::vector<std::string> camera_ids;
  health_t health_msg{};
  bool has_rig = false;
  rig_t rig_msg{};
  std::vector<uint8_t> pose_buf, spots_buf, health_buf, rig_buf;
  std::atomic<int64_t> poses{0}, spots{0}, health{0}, rigs{0}, failures{0};

  void publish_rig(int64_t t_ns) {
    if (!has_rig) return;
    rig_msg.utime = t_ns / 1000;
    if (publish(options.rig_channel, rig_msg, &rig_buf))
      rigs.fetch_add(1, std::memory_order_relaxed);
  }

  ~Impl() {
    if (lcm != nullptr) lcm_destroy(lcm);
  }

  void ensure_slots(size_t count) {
    while (spots_msgs.size() < count) {
      const size_t i = spots_msgs.size();
      std::string id = i < rig.cameras.size() ? rig.cameras[i].id : "camera" + std::to_string(i);
      spots_t m{};
      lcmio_detail::assign_truncated(&m.camera_id, id, kLcmMaxIdLength);
      spots_msgs.push_back(m);
      camera_ids.push_back(std::move(id));
    }
  }

  template <class Msg>
  bool publish(const std::string& channel, const Msg& m, std::vector<uint8_t>* buf) {
    const int n = m.getEncodedSize();
    if (n <= 0) {
      failures.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    if (buf->size() < static_cast<size_t>(n)) buf->resize(static_cast<size_t>(n));  // warm-up
    if (m.encode(buf->data(), 0, n) != n ||
        lcm_publish(lcm, channel.c_str(), buf->data(), static_cast<unsigned>(n)) != 0) {
      failures.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    return true;
  }
};

LcmPublisher::LcmPublisher(const LcmOptions& options, const Rig& rig, const rig_t* rig_description)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = options;
  m.rig = rig;
  m.lcm = lcmio_detail::create_lcm(options.url, "LCM publisher");
  m.ensure_slots(rig.cameras.size());
  // Set once: to_lcm leaves source_id as it is.
  m.pose_msg.source_id = options.source_id;
  m.health_msg.source_id = options.source_id;

  // Every buffer and string at its final size now, so that no pose and no snapshot allocates.
  reserve_for(m.pose_msg, &m.pose_buf);
  spots_t longest{};
  longest.camera_id.assign(kLcmMaxIdLength, 'x');
  reserve_for(longest, &m.spots_buf);
  for (int i = 0; i < health_t::MAX_CAMERAS; ++i)
    m.health_msg.camera_id[i].reserve(kLcmMaxIdLength);
  for (int i = 0; i < health_t::MAX_STAGES; ++i)
    m.health_msg.stage_name[i].reserve(kLcmMaxIdLength);
  m.health_msg.message.reserve(kLcmMaxMessageLength);
  health_t longest_health{};
  for (int i = 0; i < health_t::MAX_CAMERAS; ++i)
    longest_health.camera_id[i].assign(kLcmMaxIdLength, 'x');
  for (int i = 0; i < health_t::MAX_STAGES; ++i)
    longest_health.stage_name[i].assign(kLcmMaxIdLength, 'x');
  longest_health.message.assign(kLcmMaxMessageLength, 'x');
  longest_health.source_id.assign(kLcmMaxSourceIdLength, 'x');
  longest_health.version.assign(kLcmMaxIdLength, 'x');
  reserve_for(longest_health, &m.health_buf);
  if (rig_description) {
    m.has_rig = true;
    m.rig_msg = *rig_description;
    m.rig_msg.source_id = options.source_id;
    m.health_msg.version = rig_description->version;
    reserve_for(m.rig_msg, &m.rig_buf);
    m.publish_rig(realtime_ns());  // at start-up: before the first pose
  }
}

LcmPublisher::~LcmPublisher() = default;

void LcmPublisher::on_pose(const PoseOutput& pose) {
  Impl& m = *impl_;
  to_lcm(pose, m.rig, realtime_ns(), &m.pose_msg);
  if (m.publish(m.options.pose_channel, m.pose_msg, &m.pose_buf))
    m.poses.fetch_add(1, std::memory_order_relaxed);
  for (size_t c = 0; c < pose.cameras.size(); ++c) {
    const CameraSpots& cs = pose.cameras[c];
    if (!cs.present) continue;
    if (c >= m.spots_msgs.size()) m.ensure_slots(c + 1);  // a camera the rig did not list
    spots_t& msg = m.spots_msgs[c];
    to_lcm(cs, pose.seq, pose.t_ns, m.camera_ids[c], &msg);
    if (m.publish(m.options.spots_channel, msg, &m.spots_buf))
      m.spots.fetch_add(1, std::memory_order_relaxed);
  }
}

void LcmPublisher::on_health(const HealthSnapshot& health) {
  Impl& m = *impl_;
  // The rig first: a consumer that starts listening has it by the health that follows.
  m.publish_rig(health.t_ns);
  to_lcm(health, &m.health_msg);
  if (m.publish(m.options.health_channel, m.health_msg, &m.health_buf))
    m.health.fetch_add(1, std::memory_order_relaxed);
}

LcmPublisher::Counters LcmPublisher::counters() const {
  Counters c;
  c.poses = impl_->poses.load(std::memory_order_relaxed);
  c.spots = impl_->spots.load(std::memory_order_relaxed);
  c.health = impl_->health.load(std::memory_order_relaxed);
  c.rigs = impl_->rigs.load(std::memory_order_relaxed);
  c.failures = impl_->failures.load(std::memory_order_relaxed);
  return c;
}

}  // namespace planepose

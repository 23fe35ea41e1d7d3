#include "support/netns.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace planepose::testing {

namespace {

std::string g_problem = "enter_private_netns() was not called";

bool has_address(const char* address) {
  in_addr want{};
  inet_pton(AF_INET, address, &want);
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return false;
  bool found = false;
  for (ifaddrs* i = list; i != nullptr; i = i->ifa_next)
    if (i->ifa_addr != nullptr && i->ifa_addr->sa_family == AF_INET &&
        reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr.s_addr == want.s_addr)
      found = true;
  freeifaddrs(list);
  return found;
}

bool write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  return static_cast<bool>(out);
}

// Where unshare(CLONE_NEWNET) is refused: a user namespace in which the caller is root (and so
// holds CAP_NET_ADMIN over the new network namespace), as `unshare -rn` makes.
std::string enter_user_and_net_namespace() {
  const uid_t uid = geteuid();
  const gid_t gid = getegid();
  if (unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0)
    return std::string("unshare(CLONE_NEWUSER | CLONE_NEWNET) failed: ") + std::strerror(errno) +
           " (unprivileged user namespaces disabled? try: sysctl "
           "kernel.unprivileged_userns_clone=1,"
           " or run the test as root)";
  // setgroups must be denied before an unprivileged process may write gid_map.
  write_file("/proc/self/setgroups", "deny");
  if (!write_file("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1\n"))
    return "cannot write /proc/self/uid_map in the new user namespace";
  if (!write_file("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1\n"))
    return "cannot write /proc/self/gid_map in the new user namespace";
  return {};
}

}  // namespace

std::string enter_private_netns() {
  if (has_address("127.0.0.2")) return {};
  std::string root_note;
  bool entered = false;
  if (geteuid() == 0) {
    entered = unshare(CLONE_NEWNET) == 0;
    if (!entered)
      root_note = std::string("unshare(CLONE_NEWNET) as root: ") + std::strerror(errno) + "; ";
  }
  if (!entered) {
    const std::string why = enter_user_and_net_namespace();
    if (!why.empty()) return root_note + why;
  }
  // The commands of docs/network.md; their output goes to the test log.
  const int rc = std::system(
      "ip link set lo up && ip addr add 127.0.0.2/8 dev lo && ip link set lo multicast on && "
      "ip route add 224.0.0.0/4 dev lo");
  if (rc != 0)
    return "setting up the namespace's loopback failed (exit status " + std::to_string(rc) +
           " of: ip link set lo up; ip addr add 127.0.0.2/8 dev lo; ip link set lo multicast on; "
           "ip route add 224.0.0.0/4 dev lo; is iproute2 installed?)";
  if (!has_address("127.0.0.2")) return "127.0.0.2 missing after ip addr add";
  return {};
}

const std::string& netns_problem() {
  return g_problem;
}

void set_netns_problem(const std::string& problem) {
  g_problem = problem;
}

}  // namespace planepose::testing

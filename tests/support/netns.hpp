// A private network namespace for the simulated-camera tests (docs/network.md): loopback up
// with a second address 127.0.0.2 and a multicast route, so that two fake cameras and LCM's
// udpm multicast run without touching the machine's network.
#pragma once

#include <string>

namespace planepose::testing {

// Moves this process into a fresh network namespace and sets up its loopback. Must run while
// the process is single-threaded (an unprivileged user namespace requires it): call it first
// thing in main(). As root it uses a plain network namespace; otherwise (or where that is
// refused) a user namespace that maps the caller to root, as `unshare -rn` does. Returns an
// empty string on success, else why it failed. When this process already has 127.0.0.2 (run
// under `unshare -rn` by hand), it changes nothing.
std::string enter_private_netns();

// The result of the call above, for the tests to GTEST_SKIP on (empty = namespace ready).
const std::string& netns_problem();
void set_netns_problem(const std::string& problem);

}  // namespace planepose::testing

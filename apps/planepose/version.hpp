// The version of this planepose build and the commit it was built from (cmake/version.cmake).
#pragma once

#include <string>

namespace planepose::app {

// "0.1.0 (commit 3f2a9c1d0e4b)", "-dirty" after the commit when the tree had changes; "commit
// unknown" when built outside a git checkout.
std::string version_text();

}  // namespace planepose::app

#include "version.hpp"

#include "planepose_build_version.h"

namespace planepose::app {

std::string version_text() {
  return std::string(PLANEPOSE_VERSION) + " (commit " + PLANEPOSE_COMMIT + ")";
}

}  // namespace planepose::app

// What the association tests start from: the paper rig (config/paper-rig.yaml, loaded once), its
// associator and a result to fill.
#pragma once

#include <gtest/gtest.h>

#include "planepose/associate.hpp"
#include "planepose/config.hpp"

namespace planepose::testing {

inline const Config& paper_rig() {
  static const Config c = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  return c;
}

class PaperRigAssociation : public ::testing::Test {
 protected:
  const Config& cfg = paper_rig();
  const Rig& rig = cfg.rig;
  Associator assoc{rig, cfg.solver, cfg.association};
  AssociationResult r;
};

}  // namespace planepose::testing

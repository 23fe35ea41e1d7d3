// The error statistics a listener computed, against the ones the test injected, key by key.
#pragma once

#include <gtest/gtest.h>

#include "planepose/study.hpp"

namespace planepose::testing {

inline void expect_error_stats_near(const ErrorStats& got, const ErrorStats& want, double tol) {
  for (size_t i = 0; i < kNumErrorKeys; ++i) {
    EXPECT_NEAR(got.max[i], want.max[i], tol) << "max " << kErrorKeyNames[i];
    EXPECT_NEAR(got.rms[i], want.rms[i], tol) << "rms " << kErrorKeyNames[i];
    EXPECT_NEAR(got.mean[i], want.mean[i], tol) << "mean " << kErrorKeyNames[i];
    EXPECT_NEAR(got.std[i], want.std[i], tol) << "std " << kErrorKeyNames[i];
  }
}

}  // namespace planepose::testing

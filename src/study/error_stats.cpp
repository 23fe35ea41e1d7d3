// ErrorAccumulator: the error statistics of every study, listener and report (study.hpp).
#include <algorithm>
#include <cmath>

#include "planepose/study.hpp"

namespace planepose {

void ErrorAccumulator::add(const ErrorVector& e) {
  for (int k = 0; k < kNumErrorKeys; ++k) {
    sum_[k] += e[k];
    sumsq_[k] += e[k] * e[k];
    maxabs_[k] = std::max(maxabs_[k], std::abs(e[k]));
  }
  ++n_;
}

ErrorStats ErrorAccumulator::stats() const {
  ErrorStats s;
  s.samples = n_;
  s.failures = failures_;
  if (n_ == 0) return s;
  const double n = static_cast<double>(n_);
  for (int k = 0; k < kNumErrorKeys; ++k) {
    s.max[k] = maxabs_[k];
    s.mean[k] = sum_[k] / n;
    s.rms[k] = std::sqrt(sumsq_[k] / n);
    const double var = sumsq_[k] / n - s.mean[k] * s.mean[k];
    s.std[k] = n_ > 1 ? std::sqrt(std::max(0.0, var) * n / (n - 1.0)) : 0.0;
  }
  return s;
}

}  // namespace planepose

// Helpers shared by the lcmio sources (not installed).
#pragma once

#include <lcm/lcm.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace planepose::lcmio_detail {

// out = in cut to max_bytes at a UTF-8 character boundary, in out's existing capacity.
void assign_truncated(std::string* out, const std::string& in, size_t max_bytes);

// lcm_create(url) or std::runtime_error naming the URL, `who` and how to give udpm its
// multicast route.
lcm_t* create_lcm(const std::string& url, const char* who);

}  // namespace planepose::lcmio_detail

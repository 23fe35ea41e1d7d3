// Helpers shared by the files of planepose::report (internal).
#pragma once

#include <string>

namespace planepose::report_detail {

// The whole text into PATH; std::runtime_error naming the file when it cannot be written.
void write_file(const std::string& path, const std::string& text);
// Creates DIR and its parents; std::runtime_error when it cannot, or DIR is not a folder.
void make_dir(const std::string& dir);
// A number for a gnuplot data file or a CSV cell (%.10g; "NaN" when not finite).
std::string number(double v);
// A gnuplot single-quoted string.
std::string quoted(const std::string& s);

}  // namespace planepose::report_detail

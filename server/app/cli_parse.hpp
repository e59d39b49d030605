#pragma once
// Parsing of the command line's text values, shared by the sub-commands: every failure is a
// reach::InvalidArgument that names the option, the text and what is allowed.
#include <string>
#include <vector>

namespace reach::app {

std::vector<std::string> split_list(const std::string& s, char sep = ',');  // empty items dropped
double parse_number(const std::string& option, const std::string& s, const std::string& allowed = "a number");
int parse_integer(const std::string& option, const std::string& s);
// "A,B,C" → numbers; at least `min_count` of them.
std::vector<double> parse_number_list(const std::string& option, const std::string& s, const std::string& allowed,
                                      std::size_t min_count = 1);

}  // namespace reach::app

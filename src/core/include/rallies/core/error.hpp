#pragma once
// The one exception type of rallies: thrown on bad input (files, configs, arguments) with a
// message that names what is wrong and where. The CLI prints it and exits non-zero.
#include <stdexcept>
#include <string>

namespace rallies {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace rallies

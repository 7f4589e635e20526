// libplanet: the exception the library throws for bad or unusable data.
#pragma once

#include <stdexcept>

namespace planet {

/// Bad or unusable input data (a missing, corrupt or unsupported file, a
/// georeferencing we refuse, a damaged pyramid): the message names the input
/// and the problem. Bad arguments to a function are std::invalid_argument.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace planet

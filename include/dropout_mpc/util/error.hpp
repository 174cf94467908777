#pragma once
/// @file error.hpp
/// Error types crossing the library boundary. The library never prints or exits: it throws
/// InputError for bad user input (the CLI maps it to exit code 2) and RuntimeFailure for an
/// environment failure such as an unwritable directory (exit code 1).
#include <stdexcept>
#include <string>

namespace dmpc {

/// Bad user input: a malformed file, a wrong key, an out-of-range value. The message is one
/// line that names the file and the key or line.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A failure of the environment (disk full, directory not writable, interrupted).
class RuntimeFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dmpc

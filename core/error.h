// The error types of the project's error policy (STYLE.md, "Errors: one policy").
#pragma once

#include <stdexcept>
#include <string>

namespace mocap {

// Bad input from outside the program: a malformed or unreadable file, a bad config value or a
// bad command-line argument. The message names the file (or option), the field and what was
// expected. The app catches it at the top and exits non-zero.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// Checks an internal invariant; a failure is a bug, never bad input.
#define MOCAP_CHECK(condition)                                                          \
  do {                                                                                  \
    if (!(condition)) ::mocap::internal::CheckFailed(#condition, __FILE__, __LINE__);   \
  } while (false)

namespace internal {
[[noreturn]] void CheckFailed(const char* condition, const char* file, int line);
}  // namespace internal

}  // namespace mocap

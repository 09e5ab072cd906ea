// WLA3_CHECK: for broken invariants only (a bug in wla3, never bad user input).
// On failure it prints "[file:line] CHECK failed: cond: message" to stderr and aborts.
// Bad input, files, peers and specs are reported with Status instead (status.h).
#pragma once

#include <sstream>
#include <string>

namespace wla3::internal {
[[noreturn]] void CheckFailed(const char* file, int line, const char* cond, const std::string& msg);
}  // namespace wla3::internal

#define WLA3_CHECK(cond) \
  while (!(cond)) ::wla3::internal::CheckMessage(__FILE__, __LINE__, #cond).stream()

namespace wla3::internal {
// Collects the streamed message and fails in its destructor.
class CheckMessage {
 public:
  CheckMessage(const char* file, int line, const char* cond)
      : file_(file), line_(line), cond_(cond) {}
  [[noreturn]] ~CheckMessage() { CheckFailed(file_, line_, cond_, out_.str()); }
  std::ostringstream& stream() { return out_; }

 private:
  const char* file_;
  int line_;
  const char* cond_;
  std::ostringstream out_;
};
}  // namespace wla3::internal

#define WLA3_CHECK_EQ(a, b) WLA3_CHECK((a) == (b)) << "(" << (a) << " vs " << (b) << ") "
#define WLA3_CHECK_LT(a, b) WLA3_CHECK((a) < (b)) << "(" << (a) << " vs " << (b) << ") "
#define WLA3_CHECK_LE(a, b) WLA3_CHECK((a) <= (b)) << "(" << (a) << " vs " << (b) << ") "
#define WLA3_CHECK_GE(a, b) WLA3_CHECK((a) >= (b)) << "(" << (a) << " vs " << (b) << ") "
#define WLA3_CHECK_GT(a, b) WLA3_CHECK((a) > (b)) << "(" << (a) << " vs " << (b) << ") "

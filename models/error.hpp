#pragma once
// The project's one error hierarchy. Exceptions are for bad input and broken
// invariants only; solver outcomes are status values. `main` catches these once
// and maps them to exit statuses:
//   InputError    -> 2  (a file, a flag or a value the user can fix)
//   InternalError -> 3  (a broken invariant: a bug in asnde-audit)
#include <stdexcept>
#include <string>

namespace asnde {

/// Exit statuses of the asnde-audit program.
enum ExitStatus : int { kExitOk = 0, kExitCheckFailed = 1, kExitBadInput = 2, kExitInternal = 3 };

/// Bad input: names the file, the place inside it (a JSON path such as
/// `/metric/layers/1/weight/3`, or a CSV line and column), what was expected,
/// what was found, and a likely fix.
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string where, std::string problem, std::string fix = {});
  const std::string& file() const { return file_; }
  const std::string& where() const { return where_; }
  const std::string& problem() const { return problem_; }
  const std::string& fix() const { return fix_; }

 private:
  std::string file_, where_, problem_, fix_;
};

/// Text from an input file made safe to print on a terminal or in one line of
/// a Markdown table: control bytes (newlines too) and bytes that are not valid
/// UTF-8 become \xNN; valid UTF-8 is kept.
std::string printable(const std::string& s);

/// A check the user asked for did not pass (exit status 1; the output is complete).
class CheckFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A broken invariant inside the toolkit.
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

}  // namespace asnde

// libFuzzer target: the path-file reader (libfit::io::ReadPathFile, contract
// section 5) on arbitrary bytes; a program it accepts is then planned by the
// interpolator (Interpolator::Load, whose errors become located InputErrors
// via ThrowPlanError) and run for a bounded number of ticks. Any outcome but
// a Program, an InputError or a plan error (a crash, a sanitizer report, an
// exception of another type) is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "libfit/interp/interpolator.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/path_file.hpp"

namespace li = libfit::interp;

namespace {

void Check(bool ok) {
  if (!ok) std::abort();
}

constexpr long kMaxTicks = 20000;  // bounded run per input (20 s at 1 ms)

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  li::Program program;
  try {
    program = libfit::io::ReadPathFile(text, "fuzz.json");
  } catch (const libfit::io::InputError& e) {
    Check(e.file() == "fuzz.json" && e.line() >= 0 && e.column() >= 0);
    return 0;
  }
  Check(!program.segments.empty());
  for (li::Method method : {li::Method::kDual, li::Method::kSingle}) {
    li::Interpolator ip;
    li::PlanError plan_error;
    if (!ip.Load(program, method, &plan_error)) {
      try {
        libfit::io::ThrowPlanError(text, "fuzz.json", plan_error);
      } catch (const libfit::io::InputError& e) {
        Check(e.file() == "fuzz.json");
      }
      continue;
    }
    li::JointSetpoint sp;
    for (long k = 0; k < kMaxTicks; ++k) {
      const li::Status st = ip.Tick(&sp);
      if (st == li::Status::kFinished) break;
      if (st == li::Status::kNotLoaded) std::abort();
    }
  }
  return 0;
}

// Reader of interpolator path files (PATH.json, docs/formats.md) into an
// interp::Program. Strict: unknown keys (except "_comment"-style keys starting
// with '_'), wrong types and non-finite numbers are errors. Every defect is an
// InputError naming the file, the line and column of the offending value (or
// of its deepest existing parent) and its JSON pointer (e.g. "/segments/2/to").
#pragma once

#include <string>
#include <string_view>

#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/program.hpp"

namespace libfit::io {

// Parses a path file held in memory; `name` is used in error messages.
// Throws InputError on any defect.
interp::Program ReadPathFile(std::string_view text, const std::string& name);

// Throws the InputError for a planning error of the interpolator (from
// Interpolator::Load or TuneOverlaps on the program read from `text`),
// located at the segment and key it names.
[[noreturn]] void ThrowPlanError(std::string_view text, const std::string& name, const interp::PlanError& error);

}  // namespace libfit::io

// The one writer of compensation files (schema and loader:
// libfit/runtime/comp_file.hpp; layout: docs/comp_file.md). Offline: it
// projects the model onto the paper's table (legacy.hpp ProjectToPaper).
// The text is returned, not written: the CLI stages it with its other
// outputs through io::OutputSet (all renamed into place at commit).
//
// Namespace libfit::exporter: `export` is a C++ keyword.
#pragma once

#include <string>

#include "libfit/runtime/comp_file.hpp"

namespace libfit::exporter {

// Canonical file text (pretty JSON + checksum) of the pruned model
// (runtime::PruneModel) with its legacy table. Throws std::invalid_argument
// when runtime::ValidateCompFile fails.
std::string SerializeCompFile(const runtime::CompFile& file);

}  // namespace libfit::exporter

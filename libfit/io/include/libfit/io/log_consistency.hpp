// Logs that contradict each other: the logs of one fit, and a log checked
// against a compensation file, must describe one robot. Compared where both
// sides say: `# robot_id` and the strokes `# x_max_mm`, `# z_max_mm` (as
// numbers). A contradiction is an InputError naming both files (with the
// metadata line when the file has it).
#pragma once

#include <string>
#include <vector>

#include "libfit/io/log.hpp"

namespace libfit::io {

// Every pair of logs (the first log that states a key against each later one).
void CheckSameRobot(const std::vector<const Log*>& logs);

// A log against the robot a compensation file was fitted for (its
// provenance robot_id; "" = unknown, nothing to compare). `comp_path` names
// the file in the message.
void CheckLogRobot(const Log& log, const std::string& robot_id, const std::string& comp_path);

}  // namespace libfit::io

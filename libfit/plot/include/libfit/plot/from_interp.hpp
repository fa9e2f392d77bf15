// Glue: the path plot (path_plot.hpp) of an interpolator program.
#pragma once

#include <ostream>
#include <string>

#include "libfit/interp/program.hpp"
#include "libfit/plot/path_plot.hpp"

namespace libfit::plot {

// Runs the program with the single and the dual method (the one it cannot run
// is left out and named in notes, e.g. single when acc != dec != overlap) and
// collects the TCP path, the signed path error (paper Table 2) and the
// overlap windows of the dual run. Throws std::invalid_argument when neither
// method loads (the caller reports its own load error first).
PathPlotData MakePathPlotData(const interp::Program& program, std::string* notes = nullptr);

// MakePathPlotData + RenderPathPlot, PNG bytes to out (an OutputSet stream,
// committed by the caller with its other outputs). Returns the notes.
std::string WriteInterpPlot(const interp::Program& program, std::ostream& out, const std::string& title = {});

}  // namespace libfit::plot

// The data of a fit: dwell groups built from one or more logs (sessions).
//
// Fitting raw rows is wasteful: a robot dwells at each pose for many tracker
// samples. Consecutive settled samples at the same pose (same station, z, x,
// theta, T within tolerance) form one DwellGroup, reduced to a robust mean
// (median / MAD trimmed) with its standard error. The fit works on groups, so
// a 1M-row log costs little more than reading it, and the groups (not the
// correlated samples) are the independent units of hold-out and diagnosis.
//
// Where a log carries the tracker's per-sample standard uncertainty (u_X_mm,
// u_Y_mm, u_Z_mm, or u_mm split as u / sqrt(3) per axis; io/log.hpp), it
// replaces the pooled scatter as the prior of each group's per-sample std: a
// group of one stop-and-measure point then has the instrument's u.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "libfit/prep/classify.hpp"
#include "libfit/io/log.hpp"

namespace libfit::fit {

struct GroupingOptions {
  double pose_tol_mm = 0.01;     // z, x, T: a change larger than this starts a new group
  double theta_tol_deg = 0.001;  // theta (wrapped difference)
  int min_samples = 1;           // groups with fewer kept samples are dropped (counted)
  double trim_k = 3.5;           // a sample deviating > trim_k robust sigmas (any axis) is trimmed
  double sigma_min_mm = 1e-4;    // floor of a per-sample standard deviation (tracker resolution)
  double pose_key_tol_mm = 0.5;  // pose identity for pass numbering (revisits of the same pose)
  double pose_key_tol_deg = 0.05;
  // Channels whose change also starts a new group (e.g. "payload_kg"); others are averaged.
  std::vector<std::string> split_channels;
  // Also every extra log channel whose values are all integers with at most
  // this many levels (an arm number, a payload setting): a dwell during which
  // such a state changes is two groups, not one at a level that does not
  // exist (fork 1.5). 0: off.
  int split_integer_levels = 8;

  bool IsValid(std::string* error) const;
};

// A tracker station of one session (stations of different logs are different).
struct Station {
  int session = 0;     // index into FitProblem::sessions
  int id = 0;          // the log's station number
  std::string label;   // "<log file>#<id>"
  bool leveled = false;  // log metadata oriented_to_gravity: true (the tracker's Z is up)
};

struct DwellGroup {
  int session = 0;
  int station = 0;           // index into FitProblem::stations
  int pass = 0;              // 0 for the first visit of this pose, 1 for the next, ...
  // Run of consecutive groups of one session at the same station, theta, z
  // and T: the program's sweep of the arm (0, 1, ... over the problem). Groups
  // of one sweep share the time-local state of the robot, so hold-out folds
  // keep them together.
  int sweep = 0;
  int count = 0;             // samples kept
  int trimmed = 0;           // samples trimmed as outliers
  long first_row = 0, last_row = 0;  // 0-based rows of the log
  long first_line = 0;       // source line of the first row (for messages)
  Eigen::Vector3d mean_mm = Eigen::Vector3d::Zero();   // robust mean of X, Y, Z (tracker frame)
  Eigen::Vector3d sigma_mm = Eigen::Vector3d::Ones();  // standard error of mean_mm per axis
  // Within-dwell scatter of the kept samples (tracker frame, per axis), for
  // the noise floor: per-sample standard deviation (NaN below 2 samples), and
  // the sums over consecutive kept samples of d_k d_k+1 and d_k^2 (d: deviation
  // from the mean, mm^2) that give the lag-1 autocorrelation when pooled.
  Eigen::Vector3d scatter_mm = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d lag1_mm2 = Eigen::Vector3d::Zero(), dev2_mm2 = Eigen::Vector3d::Zero();
  double t_s = 0.0, t_begin_s = 0.0, t_end_s = 0.0;
  double z_mm = 0.0, x_mm = 0.0, theta_deg = 0.0, T_mm = 0.0, comp_mm = 0.0;  // axis means
};

// Sample counts (REPORT.json "samples").
struct SampleCounts {
  std::size_t total = 0;
  std::size_t used = 0;                       // samples in groups after trimming
  std::size_t trimmed = 0;                    // settled samples trimmed as outliers
  std::size_t small_groups = 0;               // samples of groups below min_samples
  std::map<std::string, std::size_t> by_class;  // io::ToString(SampleClass) -> count
  // Per session: how its rows were classified (time base, settle window);
  // empty unless SetClassification was called.
  std::vector<prep::ClassifySummary> classification;
  std::vector<std::string> warnings;  // implausible accounting, with the time base found
};

struct FitProblem {
  std::vector<std::string> sessions;  // log paths (or names)
  std::vector<Station> stations;
  std::vector<DwellGroup> groups;
  // Every channel per group (mean over the group's rows): the axes t_s, z_mm,
  // x_mm, theta_deg, T_mm, comp_mm, station, then every extra and derived log
  // channel (union over logs; NaN where a log lacks it). Row-major
  // groups.size() x channel_names.size().
  std::vector<std::string> channel_names;
  std::vector<double> channels;
  double x_max_mm = 0.0, z_max_mm = 0.0;  // strokes (metadata, flags, or data maxima)
  // What the input says that looks wrong but does not stop the fit, one
  // located sentence each (e.g. a metadata stroke smaller than the data).
  std::vector<std::string> warnings;
  SampleCounts counts;
  // Channel ranges over the groups (for the compensation file's envelope).
  std::map<std::string, std::pair<double, double>> ranges;

  int num_groups() const noexcept { return static_cast<int>(groups.size()); }
  int FindChannel(const std::string& name) const noexcept;  // -1 if absent
  double channel(int group, int c) const noexcept {
    return channels[static_cast<std::size_t>(group) * channel_names.size() + static_cast<std::size_t>(c)];
  }
};

// Builds groups from logs. classes[i] (may be empty, or shorter than logs) is
// the per-row SampleClass of logs[i] (libfit::io classify); without it a row
// is settled when valid and X/Y/Z are finite. Only kSettled rows form groups.
// x_max_mm / z_max_mm <= 0: taken from metadata "x_max_mm"/"z_max_mm", else
// the data maxima. Throws io::InputError when nothing usable remains.
FitProblem MakeFitProblem(const std::vector<io::Log>& logs,
                          const std::vector<std::vector<io::SampleClass>>& classes,
                          const GroupingOptions& options, double x_max_mm = 0.0, double z_max_mm = 0.0);

// Sanity limits of the sample accounting (SetClassification warns beyond them).
inline constexpr double kMaxRelockFraction = 0.02;   // of the measured rows
inline constexpr double kMinGroupPerSettle = 0.25;   // median group duration / settle window
inline constexpr double kMaxGroupsPerStop = 3.0;     // groups per stop of the axes (+1)

// Stores each session's classification summary (summaries[i] for
// problem->sessions[i]) and collects its warnings, plus one for each
// implausible figure: more than kMaxRelockFraction of the measured rows in
// re-lock, a median group shorter than kMinGroupPerSettle x the settle
// window, more than kMaxGroupsPerStop groups per stop. Each names the
// session's sample period and time-stamp quantum.
void SetClassification(FitProblem* problem, std::vector<prep::ClassifySummary> summaries);

}  // namespace libfit::fit

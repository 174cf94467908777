#pragma once
/// @file run_directory.hpp
/// The run directory (docs/formats.md), owned in one place: its file names and CSV columns, the
/// rule that says when it is complete, and the check of every name that becomes one of its path
/// components. run writes through these names; audit, calibrate, summarize and the sweep read
/// through them.
#include <string>
#include <vector>

namespace dmpc::run_dir {

// The files of a run directory.
inline constexpr const char* kConfig = "config.json";    ///< the resolved config, written first
inline constexpr const char* kSummary = "summary.json";  ///< every controller side by side, written last
// The files of each controller's directory <run>/<controller>/.
inline constexpr const char* kTrajectory = "trajectory.csv";
inline constexpr const char* kInputs = "inputs.csv";
inline constexpr const char* kMembers = "members.csv";
inline constexpr const char* kUncertainty = "uncertainty.csv";
inline constexpr const char* kCalibration = "calibration.csv";
inline constexpr const char* kSolves = "solves.csv";
inline constexpr const char* kHorizons = "horizons.csv";  ///< only with output.horizons
inline constexpr const char* kMetrics = "metrics.json";   ///< written last in the controller's directory
inline constexpr const char* kAuditCsv = "audit.csv";     ///< written by `audit`
inline constexpr const char* kAudit = "audit.json";       ///< written by `audit`

/// The columns of each CSV, in order (uncertainty.csv's interval columns follow its fixed ones).
const std::vector<std::string>& trajectory_columns();
const std::vector<std::string>& inputs_columns();
const std::vector<std::string>& members_columns();
const std::vector<std::string>& solves_columns();
const std::vector<std::string>& horizons_columns();
const std::vector<std::string>& calibration_columns();
const std::vector<std::string>& uncertainty_fixed_columns();
/// A velocity-state controller's uncertainty.csv ends with these: the members' mean and std of the
/// next velocity state (v_b, omega_b), after the fixed and interval columns.
const std::vector<std::string>& uncertainty_velocity_columns();

/// Which state a controller's solves start from, which decides the trailing columns below:
/// Measured, the measured pose (trajectory.csv's row of the step: no column); Delayed, a
/// kinematic controller's pose predicted over control.delay (from_x, from_y, from_theta);
/// Velocity, a velocity-state controller's (x, y, theta, v_b, omega_b), its velocity state
/// estimated from the poses (and both predicted over a declared delay).
enum class SolvedFrom { Measured, Delayed, Velocity };
/// solves.csv ends with the state the step solved from (the same on every row of a step).
std::vector<std::string> solves_from_columns(SolvedFrom f);
/// A velocity-state controller's horizons.csv ends with each knot's v_b, omega_b.
const std::vector<std::string>& horizons_velocity_columns();

/// The run directory's format version, written into summary.json as "format_version". A run is
/// judged complete by the version it was written with: a file that a later version adds is
/// required only of runs written with that version or later, so existing runs stay complete. A
/// summary.json without the field was written before versions were recorded: version 0.
inline constexpr int kFormatVersion = 1;

/// Where a run file lives: <run>/ or <run>/<controller>/.
enum class Scope { Run, Controller };
/// A file that no version requires (written on request, or by another command).
inline constexpr int kNotRequired = -1;

/// One row of the table of run files, the one source for the writer, the completeness rule,
/// the docs' table (docs/formats.md) and the Python package.
struct RunFile {
  const char* key;   ///< its name in Python (rundir.FILES): "trajectory", "audit_csv"
  const char* name;  ///< the file name: "trajectory.csv"
  Scope scope;
  int required_since;      ///< a complete run of format version v holds it when 0 <= required_since <= v
  const char* written_by;  ///< "run", "run with output.horizons", "audit"
  const std::vector<std::string>& (*columns)();  ///< a CSV's columns (its fixed ones), nullptr for JSON
};
/// Every file of a run directory, in the order run writes them.
const std::vector<RunFile>& run_files();

/// The files every controller directory of a complete run of format `version` holds (horizons.csv
/// and the audit's files aside).
std::vector<std::string> controller_files(int version = kFormatVersion);

/// <run>/<name> and <run>/<controller>/<name>.
std::string file(const std::string& run, const char* name);
std::string controller_file(const std::string& run, const std::string& controller, const char* name);

struct Completeness {
  bool complete = false;
  std::string reason;  ///< why not: "does not exist", "no summary.json", "summary.json stands without ..."
};

/// A run directory is complete when summary.json (written last) parses, records a format version
/// this build reads (or none: version 0), and config.json and every file of every controller that
/// summary.json names, required at that version, stand beside it. A summary.json alone (left by
/// two writers racing on one directory, or copied by hand) is not complete.
Completeness check_complete(const std::string& run);
bool is_complete(const std::string& run);
/// Throws InputError "<run>: does not exist" or "<run>: not a complete run directory (<reason>)".
void require_complete(const std::string& run);

/// Refuses (InputError naming `what` and the value) a name that becomes one path component of a
/// directory this tool writes: empty, ".", "..", or with a '/', a backslash or a control character.
void check_path_component(const std::string& value, const std::string& what);

/// Refuses (InputError) a `path` that, after resolving "..", symlinks and the like, is not inside
/// `root`: nothing is ever written outside the directory a user named.
void check_inside(const std::string& root, const std::string& path, const std::string& what);

}  // namespace dmpc::run_dir

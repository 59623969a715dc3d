#pragma once
// A campaign's report from its table alone: the cross-run fits, the figures, the CSV and
// the markdown page. Pure functions of the table document, so that the daemon answers
// /v1/campaigns/{id}/fits and /figures from it and `chute campaign report --table FILE`
// redraws a committed campaign (docs/paper-reproduction/) without a daemon or a run.
//
// The table document (GET /v1/campaigns/{id}/table, and table.json of a report):
//
//   {"campaign": ID, "name": NAME, "state": "running" | "completed" | "cancelled",
//    "axes": [path, ...],
//    "rows": [{"job", "adaptive", "W", "theta", "seed", "axes": {path: value},
//              "status", "phase", "rerun_of": JOB | null, "set": {path: value},
//              "scalars": {name: {"value", "uncertainty", "unit"}}}, ...]}
//
// A row with `rerun_of` is a re-run of another member at other numerics (`set`): it is kept
// out of the cross-run fits and compared with the member it re-runs instead.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "chute/analysis/cross_fits.hpp"

namespace chute::analysis {

/// A number with `precision` significant digits, "-" for anything else (null, a string).
std::string format_number(const nlohmann::json& v, int precision = 4);

/// The members the cross-run fits use: every row but the re-runs.
std::vector<MemberRecord> records_from_table(const nlohmann::json& table);

/// One fit as JSON: coefficients (with the paper's value and (fitted - paper)/sigma),
/// covariance, chi^2, points with residuals, members used and excluded.
nlohmann::json fit_json(const CrossFit& f);

/// Each re-run beside the member it re-runs: for every scalar both carry, both values, the
/// relative difference and the difference over the combined uncertainty.
nlohmann::json rerun_comparisons(const nlohmann::json& table);

/// The fits document: {"campaign", "complete", "theta_c", "fits": [...], "reruns": [...]}.
nlohmann::json fits_document(const nlohmann::json& table, bool complete, const CrossFitOptions& options = {});

/// One row per member: job, status, phase, rerun_of, the axes, then every scalar and its uncertainty.
std::string table_csv(const nlohmann::json& table);

/// The figures a report draws, in order.
const std::vector<std::string>& figure_names();
/// The SVG of one figure; nullopt for a name not in figure_names().
std::optional<std::string> figure_svg(const nlohmann::json& table, const nlohmann::json& fits, const std::string& name);

/// The report page: every coefficient beside the paper's, the re-runs, then the figures.
std::string report_markdown(const nlohmann::json& table, const nlohmann::json& fits);

}  // namespace chute::analysis

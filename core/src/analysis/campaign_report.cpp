#include "chute/analysis/campaign_report.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <sstream>

#include "chute/analysis/campaign.hpp"
#include "chute/analysis/svg_chart.hpp"

namespace chute::analysis {

using nlohmann::json;

namespace {

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string fmt(const json& v, int prec = 4) { return format_number(v, prec); }

// The rows of a table document (an empty list when it has none).
const json& rows_of(const json& table) {
  static const json none = json::array();
  const auto it = table.find("rows");
  return it != table.end() && it->is_array() ? *it : none;
}

bool is_rerun(const json& row) { return row.value("rerun_of", json(nullptr)).is_string(); }

json coefficient_json(const Coefficient& k) {
  json j = {{"name", k.name}, {"value", num(k.value)}, {"uncertainty", num(k.uncertainty)},
            {"paper", k.paper ? json(*k.paper) : json(nullptr)}, {"paper_note", k.paper_note}};
  if (k.paper && std::isfinite(k.value) && std::isfinite(k.uncertainty) && k.uncertainty > 0) {
    j["deviation_sigma"] = (k.value - *k.paper) / k.uncertainty;
  }
  return j;
}

std::string csv_cell(const json& v) {
  if (v.is_null()) return "";
  std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\n") != std::string::npos) {
    std::string q = "\"";
    for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
  }
  return s;
}

json fit_named(const json& fits, const std::string& name) {
  const auto all = fits.find("fits");
  if (all == fits.end() || !all->is_array()) return nullptr;
  for (const json& x : *all) {
    if (x.value("name", "") == name) return x;
  }
  return nullptr;
}

double scalar_of(const json& row, const char* name, double* sigma = nullptr) {
  const json s = row.value("scalars", json::object()).value(name, json::object());
  const json v = s.value("value", json(nullptr)), u = s.value("uncertainty", json(nullptr));
  if (sigma) *sigma = u.is_number() ? u.get<double>() : 0.0;
  return v.is_number() ? v.get<double>() : std::nan("");
}

double tan_deg(double theta) { return std::tan(theta * 3.14159265358979323846 / 180.0); }

}  // namespace

std::string format_number(const json& v, int precision) {
  if (!v.is_number()) return "-";
  std::ostringstream s;
  s.precision(precision);
  s << v.get<double>();
  return s.str();
}

std::vector<MemberRecord> records_from_table(const json& table) {
  std::vector<MemberRecord> out;
  for (const json& r : rows_of(table)) {
    if (is_rerun(r) || !r.value("W", json(nullptr)).is_number() || !r.value("theta", json(nullptr)).is_number()) continue;
    MemberRecord m;
    m.id = r.value("job", "");
    m.W = r["W"];
    m.theta = r["theta"];
    const json seed = r.value("seed", json(nullptr));
    m.seed = seed.is_number_unsigned() ? seed.get<std::uint64_t>() : 1;
    m.status = r.value("status", "");
    const json scalars = r.value("scalars", json::object());
    for (const auto& [name, s] : scalars.items()) {
      if (!s.is_object() || !s.value("value", json(nullptr)).is_number()) continue;
      const json u = s.value("uncertainty", json(nullptr));
      m.scalars[name] = {s["value"].get<double>(), u.is_number() ? u.get<double>() : std::nan("")};
    }
    out.push_back(std::move(m));
  }
  return out;
}

json fit_json(const CrossFit& f) {
  json coeffs = json::array(), cov = json::array(), pts = json::array(), excl = json::array();
  for (const auto& k : f.coefficients) coeffs.push_back(coefficient_json(k));
  for (const auto& row : f.covariance) {
    json r = json::array();
    for (double v : row) r.push_back(num(v));
    cov.push_back(r);
  }
  for (const auto& p : f.points) {
    pts.push_back({{"members", p.members}, {"x", num(p.x)}, {"y", num(p.y)}, {"sigma", num(p.sigma)},
                   {"fitted", num(p.fitted)}, {"residual", num(p.y - p.fitted)}});
  }
  for (const auto& e : f.excluded) excl.push_back({{"member", e.member}, {"reason", e.reason}});
  json j = {{"name", f.name},    {"law", f.law},   {"ok", f.ok},    {"coefficients", coeffs},
            {"covariance", cov}, {"chi2", f.chi2}, {"dof", f.dof},  {"uncertainty_scale", f.scale},
            {"x", f.x_label},    {"y", f.y_label}, {"points", pts}, {"used", f.used},
            {"excluded", excl}};
  if (!f.ok) j["reason"] = f.reason;
  return j;
}

json rerun_comparisons(const json& table) {
  const json& rows = rows_of(table);
  json out = json::array();
  for (const json& r : rows) {
    if (!is_rerun(r)) continue;
    const std::string of = r["rerun_of"];
    const auto orig = std::find_if(rows.begin(), rows.end(), [&](const json& x) { return x.value("job", "") == of; });
    json c = {{"job", r.value("job", "")}, {"rerun_of", of}, {"set", r.value("set", json::object())},
              {"W", r.value("W", json(nullptr))}, {"theta", r.value("theta", json(nullptr))},
              {"status", r.value("status", "")},
              {"original_status", orig == rows.end() ? json(nullptr) : json(orig->value("status", ""))}};
    json scalars = json::object();
    if (orig != rows.end()) {
      const json a = orig->value("scalars", json::object()), b = r.value("scalars", json::object());
      for (const auto& [name, bv] : b.items()) {
        if (!a.contains(name) || !a[name].is_object() || !bv.is_object()) continue;
        const json x = a[name].value("value", json(nullptr)), y = bv.value("value", json(nullptr));
        if (!x.is_number() || !y.is_number()) continue;
        const json ux = a[name].value("uncertainty", json(nullptr)), uy = bv.value("uncertainty", json(nullptr));
        const double vx = x, vy = y;
        json s = {{"original", vx}, {"original_uncertainty", ux}, {"rerun", vy}, {"rerun_uncertainty", uy}};
        if (vx != 0) s["relative_difference"] = (vy - vx) / std::fabs(vx);
        if (ux.is_number() && uy.is_number()) {
          const double u = std::hypot(ux.get<double>(), uy.get<double>());
          if (u > 0) s["deviation_sigma"] = (vy - vx) / u;
        }
        scalars[name] = s;
      }
    }
    c["scalars"] = scalars;
    out.push_back(c);
  }
  return out;
}

json fits_document(const json& table, bool complete, const CrossFitOptions& options) {
  json fits = json::array();
  for (const CrossFit& f : cross_fits(records_from_table(table), options)) fits.push_back(fit_json(f));
  return {{"campaign", table.value("campaign", "")}, {"complete", complete}, {"theta_c", options.theta_c},
          {"fits", fits},                             {"reruns", rerun_comparisons(table)}};
}

std::string table_csv(const json& table) {
  std::set<std::string> names;
  const json& rows = rows_of(table);
  for (const json& r : rows) {
    const json scalars = r.value("scalars", json::object());
    for (const auto& [name, v] : scalars.items()) names.insert(name);
  }
  std::ostringstream o;
  o << "job,status,phase";
  const json axes = table.value("axes", json::array());
  for (const json& a : axes) o << "," << csv_cell(a);
  const bool reruns = std::any_of(rows.begin(), rows.end(), is_rerun);
  if (reruns) o << ",rerun_of,set";
  for (const std::string& n : names) o << "," << n << "," << n << "_uncertainty";
  o << "\n";
  for (const json& r : rows) {
    o << csv_cell(r.value("job", json(nullptr))) << "," << csv_cell(r.value("status", json(nullptr))) << ","
      << csv_cell(r.value("phase", json(nullptr)));
    const json ax = r.value("axes", json::object());
    for (const json& a : axes) o << "," << csv_cell(ax.value(a.get<std::string>(), json(nullptr)));
    if (reruns) {
      const json set = r.value("set", json::object());
      o << "," << csv_cell(r.value("rerun_of", json(nullptr))) << "," << csv_cell(set.empty() ? json(nullptr) : json(set.dump()));
    }
    const json sc = r.value("scalars", json::object());
    for (const std::string& n : names) {
      const json v = sc.value(n, json::object());
      o << "," << csv_cell(v.value("value", json(nullptr))) << "," << csv_cell(v.value("uncertainty", json(nullptr)));
    }
    o << "\n";
  }
  return o.str();
}

const std::vector<std::string>& figure_names() {
  static const std::vector<std::string> names = {"phase_diagram", "l_over_W",           "h_over_W", "q_star_collapse",
                                                 "theta_1",       "q_star_vs_h_over_W", "kappa",    "lambda_vs_h"};
  return names;
}

std::optional<std::string> figure_svg(const json& table, const json& fits, const std::string& name) {
  const auto& names = figure_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) return std::nullopt;
  const char* palette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  const json& rows = rows_of(table);
  svg::Doc doc(520, 400);
  const double L = 70, R = 490, T = 40, B = 340;
  std::vector<double> widths;
  struct P {
    double x, y, s, W;
    std::string mark;
  };
  std::vector<P> pts;
  std::vector<std::pair<double, double>> curve;   // the fit, dashed
  std::vector<std::pair<double, double>> paper;   // the paper's law, dotted grey
  std::string xt, yt, title;
  bool logy = false, logx = false;
  const auto width_of = [&](const std::string& job) {
    for (const json& r : rows) {
      if (r.value("job", "") == job && r.value("W", json(nullptr)).is_number()) return r["W"].get<double>();
    }
    return 0.0;
  };
  const auto from_fit = [&](const json& x) {
    if (x.is_null()) return;
    xt = x["x"];
    yt = x["y"];
    title = x["law"].get<std::string>().substr(0, 70);
    for (const json& p : x["points"]) {
      if (!p["y"].is_number()) continue;
      pts.push_back({p["x"], p["y"], p["sigma"].is_number() ? p["sigma"].get<double>() : 0.0,
                     width_of(p["members"][0]), "o"});
      if (p["fitted"].is_number()) curve.push_back({p["x"], p["fitted"]});
    }
  };
  // every steady non-re-run member: x and y from its scalars
  const auto from_rows = [&](const std::function<double(const json&, double*)>& x,
                             const std::function<double(const json&, double*)>& y) {
    for (const json& r : rows) {
      if (is_rerun(r) || r.value("status", "") != "completed" || !r.value("W", json(nullptr)).is_number()) continue;
      double sx = 0, sy = 0;
      const double vx = x(r, &sx), vy = y(r, &sy);
      if (std::isfinite(vx) && std::isfinite(vy)) pts.push_back({vx, vy, sy, r["W"].get<double>(), "o"});
    }
  };
  const auto coefficient = [&](const json& f, std::size_t k) {
    return f.is_object() && f.value("ok", false) ? f["coefficients"][k]["value"] : json(nullptr);
  };
  if (name == "phase_diagram") {
    title = "phase diagram: steady (filled), intermittent (ring), jammed (cross)";
    xt = "W/d";
    yt = "theta [deg]";
    for (const json& r : rows) {
      if (is_rerun(r) || !r.value("phase", json(nullptr)).is_string()) continue;
      if (!r["W"].is_number() || !r["theta"].is_number()) continue;
      pts.push_back({r["W"].get<double>(), r["theta"].get<double>(), 0, 0, r["phase"]});
    }
  } else if (name == "l_over_W") {
    from_fit(fit_named(fits, "l_over_W_vs_tan_theta"));
  } else if (name == "h_over_W") {
    from_fit(fit_named(fits, "tan_theta_vs_h_over_W"));
  } else if (name == "q_star_collapse") {
    from_fit(fit_named(fits, "Q_star_quadratic"));
  } else if (name == "theta_1") {
    from_fit(fit_named(fits, "theta_1_of_W"));
    title = "theta_1(W): the lowest steady angle and the highest without, bracketed";
    curve.clear();
  } else if (name == "q_star_vs_h_over_W") {
    for (const char* n : {"Q_star_power_law_regime_I", "Q_star_power_law_regime_II"}) from_fit(fit_named(fits, n));
    title = "Q* against h/W, log-log (Table 1: exponents 7/2 in regime I, 2 in II)";
    curve.clear();
    logx = logy = true;
  } else if (name == "kappa") {
    title = "kappa = gamma-dot d/sqrt(gW) (dashed: fit above theta_c; grey: paper 0.4)";
    xt = "tan theta";
    yt = "kappa";
    from_rows([](const json& r, double*) { return tan_deg(r["theta"].get<double>()); },
              [](const json& r, double* s) { return scalar_of(r, "kappa", s); });
    const json f = fit_named(fits, "kappa_regime_II");
    const json k = coefficient(f, 0);
    if (k.is_number()) {
      for (const json& p : f["points"]) curve.push_back({p["x"], k});
    }
    for (const P& p : pts) paper.push_back({p.x, 0.4});
  } else if (name == "lambda_vs_h") {
    title = "creep decay length against h (dashed: lambda = h/s fitted; grey: s = 6)";
    xt = "h/d";
    yt = "lambda/d";
    from_rows([](const json& r, double*) { return scalar_of(r, "h"); },
              [](const json& r, double* s) { return scalar_of(r, "lambda", s); });
    const json s = coefficient(fit_named(fits, "h_over_lambda"), 0);
    for (const P& p : pts) {
      if (s.is_number() && s.get<double>() > 0) curve.push_back({p.x, p.x / s.get<double>()});
      paper.push_back({p.x, p.x / 6.0});
    }
  }
  if (pts.empty()) {
    doc.text(260, 200, "no points yet for " + name, "middle", 14);
    return doc.str();
  }
  double x0 = pts[0].x, x1 = x0, y0 = pts[0].y, y1 = y0;
  for (const P& p : pts) {
    x0 = std::min(x0, p.x);
    x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y - p.s);
    y1 = std::max(y1, p.y + p.s);
    if (std::find(widths.begin(), widths.end(), p.W) == widths.end()) widths.push_back(p.W);
  }
  for (const auto& c : paper) {
    y0 = std::min(y0, c.second);
    y1 = std::max(y1, c.second);
  }
  const auto pad = [](double& a, double& b, bool log) {
    if (log) {
      a = a > 0 ? a / 1.3 : 1e-3;
      b = b * 1.3;
    } else {
      const double m = b - a > 1e-3 * std::fabs(b) ? 0.08 * (b - a) : std::max(1e-9, 0.05 * std::fabs(b));
      a -= m;
      b += m;
    }
  };
  if (name == "phase_diagram" || name == "theta_1") {  // W from 0, so that one width is no squeezed axis
    x0 = 0;
    x1 = 1.15 * x1 + 1;
  } else {
    pad(x0, x1, logx);
  }
  pad(y0, y1, logy);
  const svg::Axis ax{x0, x1, logx, L, R}, ay{y0, y1, logy, B, T};
  doc.frame(ax, ay, svg::xml_escape(xt), svg::xml_escape(yt), svg::xml_escape(title));
  const auto draw = [&](std::vector<std::pair<double, double>> c, const char* colour, const char* dash) {
    std::vector<std::pair<double, double>> line;
    for (const auto& [x, y] : c) line.push_back({ax.map(x), ay.map(y)});
    std::sort(line.begin(), line.end());
    doc.polyline(line, colour, 1.5, dash);
  };
  draw(paper, "#999", "2,3");
  draw(curve, "#444", "5,3");
  if (name == "phase_diagram") {  // the theta_1 brackets, and the dashed theta_1(W) through their middles
    std::vector<std::pair<double, double>> mids;
    const json t1 = fit_named(fits, "theta_1_of_W");
    for (const json& p : t1.is_null() ? json::array() : t1["points"]) {
      const double W = p["x"], mid = p["y"], half = p["sigma"];
      if (!ax.inside(W)) continue;
      doc.line(ax.map(W) + 8, ay.map(mid - half), ax.map(W) + 8, ay.map(mid + half), "#1f77b4", 2);
      mids.push_back({ax.map(W) + 8, ay.map(mid)});
    }
    std::sort(mids.begin(), mids.end());
    doc.polyline(mids, "#1f77b4", 1.5, "5,3");
  }
  std::sort(widths.begin(), widths.end());
  for (const P& p : pts) {
    if (!ax.inside(p.x) || !ay.inside(p.y)) continue;
    const std::size_t k = std::find(widths.begin(), widths.end(), p.W) - widths.begin();
    const std::string col = palette[k % 6];
    const double px = ax.map(p.x), py = ay.map(p.y);
    if (p.s > 0 && ay.inside(p.y - p.s) && ay.inside(p.y + p.s)) doc.line(px, ay.map(p.y - p.s), px, ay.map(p.y + p.s), col);
    if (p.mark == "sfd" || p.mark == "o") {
      doc.circle(px, py, 4, p.mark == "sfd" ? "#2ca02c" : col);
    } else if (p.mark == "intermittent") {
      doc.circle(px, py, 5, "#ff7f0e");
      doc.circle(px, py, 3, "white");
    } else {
      doc.line(px - 4, py - 4, px + 4, py + 4, "#d62728", 2);
      doc.line(px - 4, py + 4, px + 4, py - 4, "#d62728", 2);
    }
  }
  if (name != "phase_diagram" && name != "theta_1") {
    // the legend where the points are not: top left, but for kappa (high at small tan theta)
    const double lx = name == "kappa" ? R - 60 : L + 12;
    for (std::size_t k = 0; k < widths.size(); ++k) {
      doc.circle(lx, T + 14 + 16 * k, 4, palette[k % 6]);
      doc.text(lx + 10, T + 18 + 16 * k, "W = " + svg::fmt(widths[k]), "start", 11);
    }
  }
  return doc.str();
}

std::string report_markdown(const json& table, const json& fits) {
  const json& rows = rows_of(table);
  std::size_t finished = 0;
  for (const json& r : rows) finished += r.value("phase", json(nullptr)).is_string();
  std::ostringstream o;
  o << "# Campaign " << table.value("name", "") << " (" << table.value("campaign", "") << ")\n\n"
    << "State: " << table.value("state", "") << ", " << rows.size() << " members (" << finished
    << " finished). Regimes split at theta_c = " << fmt(fits["theta_c"]) << " deg.\n\n"
    << "| fit | coefficient | fitted | uncertainty | paper | (fitted - paper)/uncertainty | members used | note |\n"
    << "|---|---|---|---|---|---|---|---|\n";
  for (const json& x : fits["fits"]) {
    for (const json& c : x["coefficients"]) {
      o << "| " << x["name"].get<std::string>() << " | " << c["name"].get<std::string>() << " | "
        << fmt(c["value"]) << " | " << fmt(c["uncertainty"], 2) << " | " << fmt(c["paper"]) << " | "
        << fmt(c.value("deviation_sigma", json(nullptr)), 2) << " | " << x["used"].size() << " | "
        << (x["ok"].get<bool>() ? c["paper_note"].get<std::string>() : "not fitted: " + x.value("reason", std::string()))
        << " |\n";
    }
  }
  const json reruns = fits.value("reruns", json::array());
  if (!reruns.empty()) {
    o << "\n## Re-runs at other numerics\n\n"
      << "| member | re-run | set | W | theta | scalar | original | re-run | relative difference | difference/uncertainty |\n"
      << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const json& r : reruns) {
      const std::string head = "| " + r["rerun_of"].get<std::string>() + " | " + r["job"].get<std::string>() + " (" +
                               r["status"].get<std::string>() + ") | `" + r["set"].dump() + "` | " + fmt(r["W"]) +
                               " | " + fmt(r["theta"]) + " | ";
      if (r["scalars"].empty()) o << head << "- | - | - | - | - |\n";
      for (const char* n : {"Q_star", "l", "h", "nu0", "V_max", "gammadot", "kappa", "lambda", "z0"}) {
        if (!r["scalars"].contains(n)) continue;
        const json& s = r["scalars"][n];
        o << head << n << " | " << fmt(s["original"]) << " +- " << fmt(s["original_uncertainty"], 2) << " | "
          << fmt(s["rerun"]) << " +- " << fmt(s["rerun_uncertainty"], 2) << " | "
          << fmt(s.value("relative_difference", json(nullptr)), 2) << " | "
          << fmt(s.value("deviation_sigma", json(nullptr)), 2) << " |\n";
      }
    }
  }
  o << "\nThe laws and their estimators are in docs/campaigns.md; table.csv holds every member, fits.json "
       "every fit with its covariance, residuals and exclusions.\n\n";
  for (const std::string& f : figure_names()) o << "![" << f << "](" << f << ".svg)\n\n";
  return o.str();
}

}  // namespace chute::analysis

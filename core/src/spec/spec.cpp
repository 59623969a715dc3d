#include "chute/spec/spec.hpp"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "chute/engine/material.hpp"
#include "chute/spec/spec_json.hpp"

namespace chute {

using nlohmann::json;

namespace {

// Reads one JSON object, refusing unknown keys and wrong types with the field's path.
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) throw SpecError(path_.empty() ? "spec" : path_, "must be a JSON object");
  }
  ~ObjectReader() = default;

  std::string field(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const json* find(const std::string& key) {
    seen_.insert(key);
    auto it = j_.find(key);
    if (it == j_.end() || it->is_null()) return nullptr;
    return &*it;
  }

  void number(const std::string& key, double& out) {
    if (const json* v = find(key)) {
      if (!v->is_number()) throw SpecError(field(key), "must be a number");
      out = v->get<double>();
      if (!std::isfinite(out)) throw SpecError(field(key), "must be finite");
    }
  }
  // Integers are range-checked before they are narrowed to the field's type, so that a value
  // too large for it is refused as sent, never wrapped.
  template <class Int>
  void integer(const std::string& key, Int& out, std::int64_t lo, std::uint64_t hi, const char* note = "") {
    if (const json* v = find(key)) out = read_integer<Int>(key, *v, lo, hi, note);
  }
  template <class Int>
  void optional_integer(const std::string& key, std::optional<Int>& out, std::int64_t lo, std::uint64_t hi) {
    if (const json* v = find(key)) out = read_integer<Int>(key, *v, lo, hi, "");
  }
  void string(const std::string& key, std::string& out) {
    if (const json* v = find(key)) {
      if (!v->is_string()) throw SpecError(field(key), "must be a string");
      out = v->get<std::string>();
    }
  }
  void boolean(const std::string& key, bool& out) {
    if (const json* v = find(key)) {
      if (!v->is_boolean()) throw SpecError(field(key), "must be true or false");
      out = v->get<bool>();
    }
  }
  const json* object(const std::string& key) { return find(key); }

  void refuse_unknown() const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (!seen_.count(it.key())) throw SpecError(field(it.key()), "unknown field");
    }
  }

 private:
  template <class Int>
  Int read_integer(const std::string& key, const json& v, std::int64_t lo, std::uint64_t hi, const char* note) {
    const auto refuse = [&](const std::string& sent, const char* why) {
      throw SpecError(field(key), "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]" +
                                      note + ", got " + sent + why);
    };
    if (v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0)) {
      const std::uint64_t u = v.is_number_unsigned() ? v.get<std::uint64_t>()
                                                     : static_cast<std::uint64_t>(v.get<std::int64_t>());
      if (u > hi || (lo > 0 && u < static_cast<std::uint64_t>(lo))) refuse(std::to_string(u), "");
      return static_cast<Int>(u);
    }
    if (v.is_number_integer()) {
      const std::int64_t i = v.get<std::int64_t>();
      if (i < lo) refuse(std::to_string(i), "");
      return static_cast<Int>(i);
    }
    if (v.is_number_float()) {
      const double d = v.get<double>();
      if (std::isfinite(d) && d == std::floor(d)) {
        // beyond 2^53 a number with a point or an exponent is no longer exact
        char sent[64];
        std::snprintf(sent, sizeof sent, std::fabs(d) < 1e21 ? "%.0f" : "%.17g", d);
        if (std::fabs(d) >= 9007199254740992.0) {
          refuse(sent, d >= static_cast<double>(lo) && d <= static_cast<double>(hi)
                           ? " (written with a point or an exponent, exact only up to 2^53)"
                           : "");
        }
        if (d < static_cast<double>(lo) || d > static_cast<double>(hi)) refuse(sent, "");
        return static_cast<Int>(d);
      }
    }
    throw SpecError(field(key), "must be an integer");
  }

  const json& j_;
  std::string path_;
  std::set<std::string> seen_;
};

// Limits of the integer fields and of the name, shared by the reader and validate().
constexpr int kMaxThreads = 256;
constexpr int kMaxKeep = 1000;
constexpr std::size_t kMaxNameLength = 128;
constexpr double kMaxRunSteps = 1e15;  ///< beyond any machine: a run of more steps never ends
constexpr double kBedSlabs = 5;        ///< slabs the volume-fraction fit needs (fits.cpp)

void require(bool ok, const std::string& field, const std::string& reason) {
  if (!ok) throw SpecError(field, reason);
}

// <d^3> of diameters uniform in [1 - p, 1 + p]: ((1+p)^4 - (1-p)^4) / (8p)
double mean_grain_volume(double p) {
  const double d3 = p > 0 ? (std::pow(1 + p, 4) - std::pow(1 - p, 4)) / (8 * p) : 1.0;
  return kPi / 6.0 * d3;
}

std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void validate_model(const NumericsSpec& n) {
  require(n.model == "explicit" || n.model == "auto", "numerics.model",
          "must be \"explicit\" or \"auto\", got \"" + n.model + "\"");
  require(n.tolerance > 0 && n.tolerance < 1, "numerics.tolerance", "must be in (0, 1), got " + fmt(n.tolerance));
}

}  // namespace

Spec from_json_value(const json& j, bool stored) {
  Spec s;
  if (stored) {
    s.geometry.base = "lattice";
    s.protocol.watch_bed = false;
  }
  ObjectReader top(j, "");
  top.string("name", s.name);
  top.integer("seed", s.seed, 0, UINT64_MAX);
  if (const json* g = top.object("geometry")) {
    ObjectReader r(*g, "geometry");
    r.number("W", s.geometry.W);
    r.number("Lx", s.geometry.Lx);
    r.optional_integer("N", s.geometry.N, 1, INT64_MAX);
    r.number("polydispersity", s.geometry.polydispersity);
    r.string("base", s.geometry.base);
    r.refuse_unknown();
  }
  if (const json* m = top.object("material")) {
    ObjectReader r(*m, "material");
    r.number("kn", s.material.kn);
    r.number("kt_over_kn", s.material.kt_over_kn);
    r.number("en", s.material.en);
    r.number("mu_gg", s.material.mu_gg);
    r.number("mu_gw", s.material.mu_gw);
    r.refuse_unknown();
  }
  if (const json* p = top.object("protocol")) {
    ObjectReader r(*p, "protocol");
    r.number("theta_start", s.protocol.theta_start);
    r.number("t_start", s.protocol.t_start);
    r.number("theta", s.protocol.theta);
    r.number("t_transient_max", s.protocol.t_transient_max);
    r.number("t_sample", s.protocol.t_sample);
    r.number("steady_window", s.protocol.steady_window);
    r.number("steady_tol", s.protocol.steady_tol);
    r.number("jam_ke", s.protocol.jam_ke);
    r.boolean("watch_bed", s.protocol.watch_bed);
    r.number("bed_z0_tol", s.protocol.bed_z0_tol);
    r.number("bed_nu_tol", s.protocol.bed_nu_tol);
    r.refuse_unknown();
  }
  auto given = [](const json* obj, const char* key) {
    return obj && obj->is_object() && obj->contains(key) && !obj->at(key).is_null();
  };
  const bool kn_given = given(j.is_object() && j.contains("material") ? &j.at("material") : nullptr, "kn");
  const bool lx_given = given(j.is_object() && j.contains("geometry") ? &j.at("geometry") : nullptr, "Lx");
  bool dt_given = false, skin_given = false;
  if (const json* n = top.object("numerics")) {
    ObjectReader r(*n, "numerics");
    dt_given = given(n, "dt_over_tc");
    skin_given = given(n, "skin");
    r.string("model", s.numerics.model);
    r.number("tolerance", s.numerics.tolerance);
    r.number("dt_over_tc", s.numerics.dt_over_tc);
    r.number("skin", s.numerics.skin);
    r.integer("threads", s.numerics.threads, 0, kMaxThreads, " (0: all cores)");
    r.optional_integer("max_steps", s.numerics.max_steps, 1, UINT64_MAX);
    r.refuse_unknown();
  }
  if (const json* sm = top.object("sampling")) {
    ObjectReader r(*sm, "sampling");
    r.number("dz", s.sampling.dz);
    r.number("dy", s.sampling.dy);
    r.integer("every", s.sampling.every, 1, INT_MAX, " steps");
    r.integer("snapshot_every", s.sampling.snapshot_every, 0, INT_MAX, " steps");
    r.refuse_unknown();
  }
  if (const json* c = top.object("checkpoint")) {
    ObjectReader r(*c, "checkpoint");
    r.number("every_t", s.checkpoint.every_t);
    r.number("every_wall_s", s.checkpoint.every_wall_s);
    r.integer("keep", s.checkpoint.keep, 1, kMaxKeep);
    r.refuse_unknown();
  }
  top.refuse_unknown();
  validate_model(s.numerics);
  if (s.numerics.model == "auto") {
    // explicit values always win
    const AutoNumerics a = auto_numerics(s.numerics.tolerance);
    if (!kn_given) s.material.kn = a.kn;
    if (!dt_given) s.numerics.dt_over_tc = a.dt_over_tc;
    if (!lx_given) s.geometry.Lx = a.Lx(s.geometry.W);
    if (!skin_given) s.numerics.skin = a.skin;
  }
  validate(s);
  return s;
}

namespace {

// Follows a JSON text as far as it parses and keeps the path of the value where it stopped
// (for a number beyond a double, which nlohmann reports without saying where).
class PathFinder final : public json::json_sax_t {
 public:
  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(json::number_integer_t) override { return value(); }
  bool number_unsigned(json::number_unsigned_t) override { return value(); }
  bool number_float(json::number_float_t, const json::string_t&) override { return value(); }
  bool string(json::string_t&) override { return value(); }
  bool binary(json::binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return open(false); }
  bool key(json::string_t& k) override {
    frames_.back().key = k;
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(true); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t, const std::string& last_token, const json::exception&) override {
    for (const Frame& f : frames_) {
      if (f.array) path_ += "[" + std::to_string(f.index) + "]";
      else path_ += (path_.empty() ? "" : ".") + f.key;
    }
    token_ = last_token;
    return false;
  }
  const std::string& path() const { return path_; }
  const std::string& token() const { return token_; }

 private:
  struct Frame {
    bool array;
    std::string key;
    std::size_t index;
  };
  bool value() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
    return true;
  }
  bool open(bool array) {
    frames_.push_back({array, {}, 0});
    return true;
  }
  bool close() {
    frames_.pop_back();
    return value();
  }
  std::vector<Frame> frames_;
  std::string path_, token_;
};

}  // namespace

json parse_spec_document(const std::string& text) {
  try {
    return json::parse(text);
  } catch (const json::out_of_range&) {
    // a number that overflows a double: a second pass finds the field it was given for
    PathFinder where;
    json::sax_parse(text, &where);
    std::string sent = where.token().substr(0, 40);
    throw SpecError(where.path().empty() ? "spec" : where.path(),
                    "the number " + sent + " is beyond the range of a double (about +-1.8e308)");
  }
}

namespace {

Spec parse_text(const std::string& json_text, bool stored) {
  json j;
  try {
    j = parse_spec_document(json_text);
  } catch (const json::parse_error& e) {
    throw SpecError("spec", std::string("malformed JSON: ") + e.what());
  }
  return from_json_value(j, stored);
}

}  // namespace

Spec parse_spec(const std::string& json_text) { return parse_text(json_text, false); }

Spec parse_stored_spec(const std::string& json_text) { return parse_text(json_text, true); }

json to_json_value(const Spec& s) {
  json j;
  j["name"] = s.name;
  j["seed"] = s.seed;
  j["geometry"] = {{"W", s.geometry.W},
                   {"Lx", s.geometry.Lx},
                   {"N", grain_count(s)},
                   {"polydispersity", s.geometry.polydispersity}};
  // the base appears only when it is the poured one: a lattice spec keeps the text, and the
  // identity, it had before the field existed (parse_stored_spec reads the omission back)
  if (s.geometry.base != "lattice") j["geometry"]["base"] = s.geometry.base;
  j["material"] = {{"kn", s.material.kn},
                   {"kt_over_kn", s.material.kt_over_kn},
                   {"en", s.material.en},
                   {"mu_gg", s.material.mu_gg},
                   {"mu_gw", s.material.mu_gw}};
  j["protocol"] = {{"theta_start", s.protocol.theta_start},
                   {"t_start", s.protocol.t_start},
                   {"theta", s.protocol.theta},
                   {"t_transient_max", s.protocol.t_transient_max},
                   {"t_sample", s.protocol.t_sample},
                   {"steady_window", s.protocol.steady_window},
                   {"steady_tol", s.protocol.steady_tol},
                   {"jam_ke", s.protocol.jam_ke}};
  // the bed watch appears only when it is on: a spec without it keeps the text, and the
  // identity, it had before the field existed (parse_stored_spec reads the omission back)
  if (s.protocol.watch_bed) {
    j["protocol"]["watch_bed"] = true;
    j["protocol"]["bed_z0_tol"] = s.protocol.bed_z0_tol;
    j["protocol"]["bed_nu_tol"] = s.protocol.bed_nu_tol;
  }
  j["numerics"] = {{"dt_over_tc", s.numerics.dt_over_tc},
                   {"skin", s.numerics.skin},
                   {"threads", s.numerics.threads},
                   {"max_steps", s.numerics.max_steps ? json(*s.numerics.max_steps) : json(nullptr)}};
  // the model appears only when it is "auto" (with the values it chose), so the canonical
  // form, and the identity, of every explicit spec is what it was before the option existed
  if (s.numerics.model != "explicit") {
    j["numerics"]["model"] = s.numerics.model;
    j["numerics"]["tolerance"] = s.numerics.tolerance;
  }
  j["sampling"] = {{"dz", s.sampling.dz}, {"dy", s.sampling.dy}, {"every", s.sampling.every}};
  // like the model: only when asked for, so that the identity of every other spec stays
  if (s.sampling.snapshot_every > 0) j["sampling"]["snapshot_every"] = s.sampling.snapshot_every;
  j["checkpoint"] = {{"every_t", s.checkpoint.every_t},
                     {"every_wall_s", s.checkpoint.every_wall_s},
                     {"keep", s.checkpoint.keep}};
  return j;
}

std::string spec_to_json(const Spec& spec) { return to_json_value(spec).dump(); }

double smallest_contact_duration(const Spec& s) {
  const double r_min = 0.5 * (1.0 - s.geometry.polydispersity);
  const double m = grain_mass(r_min);
  return contact_duration(s.material.kn, 0.5 * m, s.material.en);
}

double time_step(const Spec& s) { return s.numerics.dt_over_tc * smallest_contact_duration(s); }

int base_columns(const GeometrySpec& g) {
  return std::max(1, static_cast<int>(std::floor(g.Lx)));
}

int base_rows(const GeometrySpec& g) {
  return std::max(1, static_cast<int>(std::ceil((g.W - 1.0) / (std::sqrt(3.0) / 2.0) - 1e-9)) + 1);
}

std::int64_t base_grain_count(const GeometrySpec& g) {
  return static_cast<std::int64_t>(base_columns(g)) * base_rows(g);
}

std::int64_t default_grain_count(const GeometrySpec& g) {
  // a bed about 40 d deep at volume fraction 0.6; <d^3> = ((1+p)^4 - (1-p)^4) / (8p)
  return static_cast<std::int64_t>(std::llround(0.6 * 40.0 * g.W * g.Lx / mean_grain_volume(g.polydispersity)));
}

std::int64_t grain_count(const Spec& s) {
  return s.geometry.N ? *s.geometry.N : default_grain_count(s.geometry);
}

int resolved_threads(const Spec& s) {
  return s.numerics.threads > 0 ? s.numerics.threads : std::max(1, omp_get_num_procs());
}

namespace {

void validate_name(const std::string& name) {
  require(!name.empty() && name.size() <= kMaxNameLength, "name",
          "must be 1 to " + std::to_string(kMaxNameLength) + " characters, got " + std::to_string(name.size()));
  for (unsigned char c : name) require(c >= 0x20 && c != 0x7f, "name", "must not contain control characters");
}

// Settings each valid alone that together can never give the run's result: a time step
// longer than a phase, a transient too short for the steady test, no sample in the
// sampling period, slabs as thick as the bed. The step counts are Run::execute's.
void validate_reachable(const Spec& s) {
  const auto& p = s.protocol;
  const auto& g = s.geometry;
  const double dt = time_step(s);
  const double t_total = p.t_start + p.t_transient_max + p.t_sample;
  const std::string step = "the time step dt = " + fmt(dt) + " (numerics.dt_over_tc x the contact duration at k_n = " +
                           fmt(s.material.kn) + ")";
  require(std::isfinite(dt) && dt <= t_total, "material.kn",
          step + " is longer than the whole run (t_start + t_transient_max + t_sample = " + fmt(t_total) +
              "): the springs are far too soft");
  require(p.t_start == 0 || dt <= p.t_start, "material.kn",
          step + " is longer than the spin-up protocol.t_start = " + fmt(p.t_start) +
              ", which would take no step: stiffer springs or a longer spin-up");
  require(t_total / dt <= kMaxRunSteps, "numerics.dt_over_tc",
          "the run would take " + fmt(t_total / dt) + " steps of dt = " + fmt(dt) + ", more than " + fmt(kMaxRunSteps) +
              ": it would never end (a larger dt_over_tc or softer material.kn)");
  // the steady test compares the means over the last two windows of the diagnostic
  // points, taken every max(1, round(0.5 / dt)) steps
  const double diag = std::max(1.0, std::round(0.5 / dt)) * dt;
  const double per_window = std::round(p.steady_window / diag);
  require(per_window >= 1, "protocol.steady_window",
          "must be at least half the diagnostic interval " + fmt(diag) +
              " (the steady test compares means of points taken that far apart), got " + fmt(p.steady_window));
  // the transient ends not_steady at the first point at or past t_transient_max
  const double last_point = std::max(1.0, std::ceil((p.t_transient_max - 0.5 * dt) / diag));
  require(last_point >= 2 * per_window, "protocol.t_transient_max",
          "must be at least " + fmt(std::max(2 * p.steady_window, 2 * per_window * diag)) +
              ", two steady windows (of " + fmt(p.steady_window) + " on diagnostic points every " + fmt(diag) +
              "), for the flow ever to be judged steady, got " + fmt(p.t_transient_max));
  require(p.t_sample > 0, "protocol.t_sample",
          "must be > 0: the profiles are averages over the sampling period, and a period of 0 takes no sample");
  const double sample_steps = std::round(p.t_sample / dt);
  require(sample_steps >= s.sampling.every, "sampling.every",
          "one sample every " + std::to_string(s.sampling.every) + " steps (" + fmt(s.sampling.every * dt) +
              " time units) takes none within protocol.t_sample = " + fmt(p.t_sample) + " (" + fmt(sample_steps) +
              " steps of dt = " + fmt(dt) + ")");
  const double depth = static_cast<double>(grain_count(s)) * mean_grain_volume(g.polydispersity) / (0.6 * g.W * g.Lx);
  require(depth >= kBedSlabs * s.sampling.dz, "sampling.dz",
          "must be at most 1/" + fmt(kBedSlabs) + " of the bed's depth (about " + fmt(depth) +
              " d at volume fraction 0.6): the volume-fraction fit needs " + fmt(kBedSlabs) +
              " slabs across the bed, got " + fmt(s.sampling.dz));
}

}  // namespace

void validate(const Spec& s) {
  validate_model(s.numerics);
  validate_name(s.name);
  const auto& g = s.geometry;
  const auto& m = s.material;
  const auto& p = s.protocol;
  const auto& n = s.numerics;
  const auto& sm = s.sampling;
  require(g.base == "poured" || g.base == "lattice", "geometry.base",
          "must be \"poured\" (grains rained onto the floor, the paper's) or \"lattice\", got \"" + g.base + "\"");
  require(g.polydispersity >= 0 && g.polydispersity < 1, "geometry.polydispersity",
          "must be in [0, 1), got " + fmt(g.polydispersity));
  const double d_max = 1.0 + g.polydispersity;
  require(g.W > d_max, "geometry.W",
          "must exceed the largest grain diameter " + fmt(d_max) + " (2 x max radius), got " + fmt(g.W));
  require(g.W <= 1e4, "geometry.W", "must be <= 10000, got " + fmt(g.W));
  require(n.skin > 0 && n.skin <= 1.0, "numerics.skin", "must be in (0, 1] d, got " + fmt(n.skin));
  const double cut = d_max + n.skin;
  require(g.Lx > 2.0 * cut, "geometry.Lx",
          "must exceed twice the neighbour cut-off (2 x " + fmt(cut) + ") for the periodic images, got " + fmt(g.Lx));
  require(g.Lx <= 1e4, "geometry.Lx", "must be <= 10000, got " + fmt(g.Lx));
  require(m.kn > 0, "material.kn", "must be > 0, got " + fmt(m.kn));
  require(m.kt_over_kn >= 0, "material.kt_over_kn", "must be >= 0, got " + fmt(m.kt_over_kn));
  require(m.en > 0 && m.en <= 1, "material.en", "must be in (0, 1], got " + fmt(m.en));
  require(m.mu_gg >= 0, "material.mu_gg", "friction must be >= 0, got " + fmt(m.mu_gg));
  require(m.mu_gw >= 0, "material.mu_gw", "friction must be >= 0, got " + fmt(m.mu_gw));
  require(p.theta > 0 && p.theta < 90, "protocol.theta", "must be in (0, 90) degrees, got " + fmt(p.theta));
  require(p.theta_start > 0 && p.theta_start < 90, "protocol.theta_start",
          "must be in (0, 90) degrees, got " + fmt(p.theta_start));
  require(p.t_start >= 0, "protocol.t_start", "must be >= 0, got " + fmt(p.t_start));
  require(p.t_transient_max >= 0, "protocol.t_transient_max", "must be >= 0, got " + fmt(p.t_transient_max));
  require(p.t_sample >= 0, "protocol.t_sample", "must be >= 0, got " + fmt(p.t_sample));
  require(p.steady_window > 0, "protocol.steady_window", "must be > 0, got " + fmt(p.steady_window));
  require(p.steady_tol > 0 && p.steady_tol < 1, "protocol.steady_tol", "must be in (0, 1), got " + fmt(p.steady_tol));
  require(p.jam_ke >= 0, "protocol.jam_ke", "must be >= 0, got " + fmt(p.jam_ke));
  require(p.bed_z0_tol > 0 && p.bed_z0_tol <= 100, "protocol.bed_z0_tol",
          "must be in (0, 100] d (the largest drift of z0 between the steady windows), got " + fmt(p.bed_z0_tol));
  require(p.bed_nu_tol > 0 && p.bed_nu_tol < 1, "protocol.bed_nu_tol",
          "must be in (0, 1) (the largest drift of the creeping zone's volume fraction between the steady windows), got " +
              fmt(p.bed_nu_tol));
  const double limit = dense_stability_limit(m.en);
  require(n.dt_over_tc > 0 && n.dt_over_tc < limit, "numerics.dt_over_tc",
          "must be in (0, " + fmt(limit) + "): velocity Verlet is unstable in a dense bed above dt = 2/(sqrt(2) "
          "omega0) (a pair alone: 2/omega0), got " + fmt(n.dt_over_tc));
  require(n.threads >= 0 && n.threads <= kMaxThreads, "numerics.threads",
          "must be in [0, " + std::to_string(kMaxThreads) + "] (0: all cores), got " + std::to_string(n.threads));
  if (n.max_steps) require(*n.max_steps >= 1, "numerics.max_steps", "must be >= 1");
  require(sm.dz >= 0.01 && sm.dz <= 100, "sampling.dz", "must be in [0.01, 100] d, got " + fmt(sm.dz));
  require(sm.dy >= 0.01 && sm.dy <= g.W, "sampling.dy", "must be in [0.01, W] d, got " + fmt(sm.dy));
  require(sm.every >= 1, "sampling.every", "must be >= 1 step, got " + std::to_string(sm.every));
  require(sm.snapshot_every >= 0, "sampling.snapshot_every",
          "must be >= 0 steps (0: no trajectory), got " + std::to_string(sm.snapshot_every));
  const auto& ck = s.checkpoint;
  require(ck.every_t > 0, "checkpoint.every_t", "must be > 0, got " + fmt(ck.every_t));
  require(ck.every_wall_s > 0, "checkpoint.every_wall_s", "must be > 0 s, got " + fmt(ck.every_wall_s));
  require(ck.keep >= 1 && ck.keep <= kMaxKeep, "checkpoint.keep",
          "must be in [1, " + std::to_string(kMaxKeep) + "], got " + std::to_string(ck.keep));

  const std::int64_t base = base_grain_count(g);
  const std::int64_t count = grain_count(s);
  if (g.N) {
    require(count >= base, "geometry.N",
            "too small to cover the base: need at least " + std::to_string(base) + " grains (one layer over the " +
                std::to_string(base) + "-grain bed), got " + std::to_string(count));
  }
  // about 700 bytes per grain (arrays, neighbour list, history, force buffers)
  const double bytes = 700.0 * static_cast<double>(count + base) * std::max(1, s.numerics.threads);
  const double phys = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
  require(bytes < 0.5 * phys, "geometry.N",
          "needs about " + fmt(bytes / 1e9) + " GB, more than half of this machine's " + fmt(phys / 1e9) + " GB");
  validate_reachable(s);
}

AutoNumerics auto_numerics(double tolerance) {
  // Measured by bench/macro_sweep.sh (docs/speed-accuracy.md): W = 5, theta = 55 deg against
  // k_n = 5.6e6, dt/t_c = 0.02 (two 60-unit periods), theta = 45 deg against k_n = 5.6e6,
  // dt/t_c = 0.05. k_n = 1e5, dt/t_c = 0.1, L_X = 2W: Q* +1.8 +- 0.8 %, l +0.4 +- 2.2 %,
  // nu0 -0.1 +- 0.1 % at 55 deg; +0.8, +0.8, 0.0 % at 45 deg; the run-to-run scatter of a
  // 60-unit average is up to 3.7 % (Q*) and 2.9 % (l), so 4 % is what the sweep can vouch
  // for. Skin 0.4 is the cheapest of 0.2, 0.4, 0.8 (same results, 0.77 s per time unit
  // against 0.95 and 0.85); the paper's settings cost 19.5 s per time unit there.
  static const std::vector<AutoNumerics> kMeasured = {
      {1e5, 0.1, 2.0, 0.4, 0.04, 25.4, "sweep points skin0.4 (theta 55) and cheap45"},
  };
  for (const AutoNumerics& a : kMeasured) {
    if (a.tolerance_met <= tolerance) return a;
  }
  return AutoNumerics{5.6e6, 0.05, 0.0, 0.2, 0.0, 1.0, "the paper's settings"};
}

}  // namespace chute

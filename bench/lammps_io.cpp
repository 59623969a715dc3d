// LAMMPS data, parameter and dump files of the benchmarks (see lammps_io.hpp).
#include "lammps_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "chute/engine/material.hpp"
#include "chute/engine/simulation.hpp"
#include "chute/engine/vec3.hpp"
#include "chute/io/atomic_file.hpp"
#include "chute/measure/profiles.hpp"
#include "chute/measure/results_json.hpp"
#include "chute/scene/chute.hpp"

namespace chute::bench {

namespace fs = std::filesystem;

namespace {

// LAMMPS damping is m_eff * gamma_n * v_n with one gamma_n per pair style: it is
// set for e_n exactly for the reference pair (two grains of diameter 1) and for a
// diameter-1 grain on a wall
constexpr double kRefPairMeff = 0.5;
constexpr double kRefWallMeff = 1.0;

}  // namespace

Box bench_box(const Spec& s) {
  return Box{true, s.geometry.Lx, true, 0.5 * s.geometry.W};
}

namespace {

// printf into a growing string (the files are written whole, atomically)
template <class... A>
void append(std::string& out, const char* format, A... args) {
  char buf[256];
  const int n = std::snprintf(buf, sizeof buf, format, args...);
  out.append(buf, static_cast<std::size_t>(std::min<int>(n, sizeof buf - 1)));
}

}  // namespace

void write_data(const fs::path& path, const std::string& title, const Particles& p,
                const Box& box) {
  double ztop = 1.0;
  for (std::size_t i = 0; i < p.n; ++i) ztop = std::max(ztop, p.z[i] + p.radius[i]);
  std::string t = title + "\n\n";
  append(t, "%zu atoms\n2 atom types\n\n", p.n);
  append(t, "%.17g %.17g xlo xhi\n", 0.0, box.lx);
  append(t, "%.17g %.17g ylo yhi\n", -box.half_w, box.half_w);
  append(t, "%.17g %.17g zlo zhi\n", 0.0, std::ceil(ztop + 1.0));
  t += "\nAtoms # sphere\n\n";
  for (std::size_t i = 0; i < p.n; ++i) {
    append(t, "%zu %d %.17g %.17g %.17g %.17g %.17g\n", i + 1, i < p.n_frozen ? 2 : 1, 2.0 * p.radius[i],
           kGrainDensity, p.x[i], p.y[i], p.z[i]);
  }
  t += "\nVelocities\n\n";
  for (std::size_t i = 0; i < p.n; ++i) {
    append(t, "%zu %.17g %.17g %.17g %.17g %.17g %.17g\n", i + 1, p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i],
           p.wz[i]);
  }
  write_file_atomically(path, t);
}

std::optional<Particles> read_data(const fs::path& path, const std::string& key) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::string line;
  if (!std::getline(in, line) || line != key) return std::nullopt;

  struct Grain { long id; int type; double d, x, y, z, v[6]; };
  std::vector<Grain> grains;
  std::size_t count = 0;
  enum class Section { header, atoms, velocities } section = Section::header;
  std::vector<long> slot_of;
  while (std::getline(in, line)) {
    const auto hash = line.find('#');
    const std::string body = hash == std::string::npos ? line : line.substr(0, hash);
    if (body.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ls(body);
    std::string first;
    ls >> first;
    if (first == "Atoms") { section = Section::atoms; continue; }
    if (first == "Velocities") { section = Section::velocities; continue; }
    ls.clear();
    ls.seekg(0);
    if (section == Section::header) {
      std::size_t c = 0;
      std::string word;
      if ((ls >> c >> word) && word == "atoms") count = c;
    } else if (section == Section::atoms) {
      Grain g{};
      double rho = 0;
      if (!(ls >> g.id >> g.type >> g.d >> rho >> g.x >> g.y >> g.z)) return std::nullopt;
      grains.push_back(g);
    } else {
      long id = 0;
      double v[6];
      if (!(ls >> id >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5])) return std::nullopt;
      if (slot_of.empty()) {
        long max_id = 0;
        for (const auto& g : grains) max_id = std::max(max_id, g.id);
        slot_of.assign(static_cast<std::size_t>(max_id) + 1, -1);
        for (std::size_t k = 0; k < grains.size(); ++k) slot_of[static_cast<std::size_t>(grains[k].id)] = static_cast<long>(k);
      }
      if (id < 0 || static_cast<std::size_t>(id) >= slot_of.size() || slot_of[static_cast<std::size_t>(id)] < 0) return std::nullopt;
      std::copy(v, v + 6, grains[static_cast<std::size_t>(slot_of[static_cast<std::size_t>(id)])].v);
    }
  }
  if (count == 0 || grains.size() != count) return std::nullopt;

  // frozen grains (type 2) first, each group in id order
  std::stable_sort(grains.begin(), grains.end(), [](const Grain& a, const Grain& b) {
    if ((a.type == 2) != (b.type == 2)) return a.type == 2;
    return a.id < b.id;
  });
  Particles p;
  for (const auto& g : grains) {
    const std::size_t i = p.n;
    p.add(g.x, g.y, g.z, 0.5 * g.d, g.type == 2);
    p.vx[i] = g.v[0]; p.vy[i] = g.v[1]; p.vz[i] = g.v[2];
    p.wx[i] = g.v[3]; p.wy[i] = g.v[4]; p.wz[i] = g.v[5];
  }
  return p;
}

void write_lammps_params(const fs::path& path, const fs::path& data, const Spec& s, double theta,
                         const std::string& more) {
  const auto& m = s.material;
  const double zeta = damping_ratio(m.en);
  const Vec3 g = gravity_for(theta);
  std::string t = "# written by the chute benchmarks: parameters of " + data.filename().string() + "\n";
  t += "variable data string " + fs::absolute(data).string() + "\n";
  const std::pair<const char*, double> values[] = {
      {"dt", time_step(s)},
      {"kn", m.kn},
      {"kt", m.kn * m.kt_over_kn},
      {"gamman", 2.0 * zeta * std::sqrt(m.kn / kRefPairMeff)},
      {"gamman_wall", 2.0 * zeta * std::sqrt(m.kn / kRefWallMeff)},
      {"mu", m.mu_gg},
      {"mu_wall", m.mu_gw},
      {"ylo", -0.5 * s.geometry.W},
      {"yhi", 0.5 * s.geometry.W},
      {"skin", s.numerics.skin},
      {"gx", g.x},
      {"gz", g.z},
  };
  for (const auto& [name, v] : values) append(t, "variable %s string %.17g\n", name, v);
  write_file_atomically(path, t + more);
}

std::int64_t read_dump(const fs::path& path, const std::function<void(const DumpFrame&)>& each) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  const std::vector<std::string> need{"id", "type", "x", "y", "z", "vx", "vy", "vz",
                                      "omegax", "omegay", "omegaz", "radius"};
  DumpFrame frame;
  std::int64_t frames = 0;
  std::string line;
  auto fail = [&](const std::string& why) {
    throw std::runtime_error(path.string() + ", frame " + std::to_string(frames + 1) + " (step " +
                             std::to_string(frame.step) + "): " + why);
  };
  while (std::getline(in, line)) {
    if (line.rfind("ITEM: TIMESTEP", 0) != 0) continue;
    if (!(in >> frame.step)) fail("no step after ITEM: TIMESTEP");
    std::getline(in, line);
    std::getline(in, line);
    if (line.rfind("ITEM: NUMBER OF ATOMS", 0) != 0) fail("no ITEM: NUMBER OF ATOMS");
    std::size_t n = 0;
    if (!(in >> n) || n == 0) fail("no atom count");
    std::getline(in, line);
    std::getline(in, line);  // ITEM: BOX BOUNDS
    for (int k = 0; k < 3; ++k) std::getline(in, line);
    std::getline(in, line);
    if (line.rfind("ITEM: ATOMS", 0) != 0) fail("no ITEM: ATOMS");
    std::istringstream cols(line.substr(11));
    std::vector<std::string> names;
    for (std::string c; cols >> c;) names.push_back(c);
    std::vector<int> at;
    for (const auto& want : need) {
      const auto it = std::find(names.begin(), names.end(), want);
      if (it == names.end()) fail("no column " + want);
      at.push_back(static_cast<int>(it - names.begin()));
    }
    struct Row { double v[12]; };
    std::vector<Row> rows(n);
    std::vector<char> seen(n, 0);
    std::vector<double> field(names.size());
    for (std::size_t r = 0; r < n; ++r) {
      if (!std::getline(in, line)) fail("ends after " + std::to_string(r) + " of " + std::to_string(n) + " atoms");
      std::istringstream ls(line);
      for (auto& f : field) {
        if (!(ls >> f)) fail("short atom line: " + line);
      }
      const double id = field[static_cast<std::size_t>(at[0])];
      if (id < 1 || id > static_cast<double>(n) || seen[static_cast<std::size_t>(id) - 1]) {
        fail("atom id out of range or repeated: " + line);
      }
      const auto slot = static_cast<std::size_t>(id) - 1;
      seen[slot] = 1;
      for (std::size_t c = 0; c < need.size(); ++c) rows[slot].v[c] = field[static_cast<std::size_t>(at[c])];
    }
    frame.particles = Particles{};
    for (const Row& g : rows) {
      const std::size_t i = frame.particles.n;
      frame.particles.add(g.v[2], g.v[3], g.v[4], g.v[11], g.v[1] == 2.0);
      auto& p = frame.particles;
      p.vx[i] = g.v[5]; p.vy[i] = g.v[6]; p.vz[i] = g.v[7];
      p.wx[i] = g.v[8]; p.wy[i] = g.v[9]; p.wz[i] = g.v[10];
    }
    each(frame);
    ++frames;
  }
  return frames;
}

nlohmann::json measure_frames(const Spec& spec, std::int64_t first_step, const fs::path& dump) {
  const ChuteScene scene = build_chute(spec);
  EngineParams ep = engine_params(spec, scene.box);
  ep.gravity = gravity_for(spec.protocol.theta);
  ep.threads = 1;
  measure::ProfileSampler sampler(measure::sampler_config(spec));
  std::int64_t used = 0;
  read_dump(dump, [&](const DumpFrame& frame) {
    if (frame.step <= first_step) return;
    if (frame.particles.n != scene.particles.n || frame.particles.n_frozen != scene.particles.n_frozen) {
      throw std::runtime_error(dump.string() + ": a frame of " + std::to_string(frame.particles.n) + " grains (" +
                               std::to_string(frame.particles.n_frozen) + " frozen), the scene has " +
                               std::to_string(scene.particles.n) + " (" + std::to_string(scene.particles.n_frozen) + ")");
    }
    Simulation sim(frame.particles, ep);  // contacts from the frame's positions
    if (!sampler.begun()) sampler.begin(sim);
    sampler.sample(sim);
    ++used;
  });
  if (used == 0) throw std::runtime_error(dump.string() + ": no frame after step " + std::to_string(first_step));
  sampler.finish();
  return measure::profiles_json_value(sampler, spec, false);
}

}  // namespace chute::bench

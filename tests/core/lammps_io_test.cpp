// The LAMMPS files of the benchmarks: what LAMMPS is given is our state bit for bit, and
// what it dumps comes back in our grain order, or is refused with the frame and the reason.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../../bench/lammps_io.hpp"
#include "core/checkpoint_support.hpp"
#include "chute/measure/profiles.hpp"
#include "chute/measure/results_json.hpp"
#include "chute/run/run.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec/spec.hpp"

namespace fs = std::filesystem;
using chute::Particles;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("chute_lammps_io_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

chute::Spec small_spec() {
  chute::Spec s;
  s.geometry.W = 4;
  s.geometry.Lx = 6;
  s.geometry.N = 200;
  s.protocol.theta = 30;
  chute::validate(s);
  return s;
}

// a dump frame of `p` with the columns in `order` and the atoms listed from last to first
std::string dump_frame(const Particles& p, long step, const std::vector<std::string>& order) {
  std::string t = "ITEM: TIMESTEP\n" + std::to_string(step) + "\nITEM: NUMBER OF ATOMS\n" + std::to_string(p.n) +
                  "\nITEM: BOX BOUNDS pp ff mm\n0 6\n-2 2\n0 20\nITEM: ATOMS";
  for (const auto& c : order) t += " " + c;
  t += "\n";
  char buf[64];
  for (std::size_t k = p.n; k-- > 0;) {
    for (std::size_t c = 0; c < order.size(); ++c) {
      const std::string& name = order[c];
      double v = 0;
      if (name == "id") v = static_cast<double>(k + 1);
      else if (name == "type") v = k < p.n_frozen ? 2 : 1;
      else if (name == "x") v = p.x[k];
      else if (name == "y") v = p.y[k];
      else if (name == "z") v = p.z[k];
      else if (name == "vx") v = p.vx[k];
      else if (name == "vy") v = p.vy[k];
      else if (name == "vz") v = p.vz[k];
      else if (name == "omegax") v = p.wx[k];
      else if (name == "omegay") v = p.wy[k];
      else if (name == "omegaz") v = p.wz[k];
      else if (name == "radius") v = p.radius[k];
      std::snprintf(buf, sizeof buf, "%s%.17g", c ? " " : "", v);
      t += buf;
    }
    t += "\n";
  }
  return t;
}

const std::vector<std::string> kColumns{"radius", "id", "vz", "type", "x", "y", "z", "vx", "vy",
                                        "omegaz", "omegax", "omegay"};

}  // namespace

TEST(LammpsFiles, DataFileCarriesTheSceneBitForBit) {
  const chute::Spec s = small_spec();
  Particles p = chute::build_chute(s).particles;
  for (std::size_t i = p.n_frozen; i < p.n; ++i) p.wz[i] = 0.1 * static_cast<double>(i) / 3.0;
  const fs::path f = temp_dir("data") / "scene.data";
  chute::bench::write_data(f, "key line", p, chute::bench::bench_box(s));
  const auto back = chute::bench::read_data(f, "key line");
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->n, p.n);
  EXPECT_EQ(back->n_frozen, p.n_frozen);
  EXPECT_EQ(back->x, p.x);
  EXPECT_EQ(back->z, p.z);
  EXPECT_EQ(back->radius, p.radius);
  EXPECT_EQ(back->wz, p.wz);
  EXPECT_FALSE(chute::bench::read_data(f, "another key").has_value());
}

TEST(LammpsFiles, DumpFramesComeBackInOurGrainOrderWhateverTheColumnAndAtomOrder) {
  const chute::Spec s = small_spec();
  Particles p = chute::build_chute(s).particles;
  for (std::size_t i = p.n_frozen; i < p.n; ++i) {
    p.vx[i] = 1.0 + static_cast<double>(i) / 7.0;
    p.wy[i] = -static_cast<double>(i) / 11.0;
  }
  const fs::path f = temp_dir("dump") / "frames.dump";
  {
    std::ofstream out(f);
    out << dump_frame(p, 1000, kColumns) << dump_frame(p, 1500, kColumns);
  }
  std::vector<long> steps;
  const auto frames = chute::bench::read_dump(f, [&](const chute::bench::DumpFrame& fr) {
    steps.push_back(static_cast<long>(fr.step));
    EXPECT_EQ(fr.particles.n, p.n);
    EXPECT_EQ(fr.particles.n_frozen, p.n_frozen);
    EXPECT_EQ(fr.particles.x, p.x);
    EXPECT_EQ(fr.particles.vx, p.vx);
    EXPECT_EQ(fr.particles.wy, p.wy);
    EXPECT_EQ(fr.particles.radius, p.radius);
    EXPECT_EQ(fr.particles.mass, p.mass);
  });
  EXPECT_EQ(frames, 2);
  EXPECT_EQ(steps, (std::vector<long>{1000, 1500}));
}

TEST(LammpsFiles, MalformedDumpIsRefusedWithTheFrameAndTheReason) {
  const chute::Spec s = small_spec();
  const Particles p = chute::build_chute(s).particles;
  const fs::path dir = temp_dir("bad");
  auto refused = [&](const std::string& text) -> std::string {
    const fs::path f = dir / "bad.dump";
    std::ofstream(f) << text;
    try {
      chute::bench::read_dump(f, [](const chute::bench::DumpFrame&) {});
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  std::vector<std::string> no_spin = kColumns;
  no_spin.erase(std::find(no_spin.begin(), no_spin.end(), "omegaz"));
  EXPECT_NE(refused(dump_frame(p, 10, no_spin)).find("no column omegaz"), std::string::npos);

  std::string good = dump_frame(p, 20, kColumns);
  std::string cut = good.substr(0, good.rfind('\n', good.size() - 2) + 1);  // last atom missing
  const std::string why = refused(dump_frame(p, 10, kColumns) + cut);
  EXPECT_NE(why.find("frame 2"), std::string::npos) << why;
  EXPECT_NE(why.find("ends after"), std::string::npos) << why;

  std::string twice = good;  // the first atom line repeated over the second
  const auto first = twice.find("ITEM: ATOMS");
  const auto l1 = twice.find('\n', first) + 1;
  const auto l2 = twice.find('\n', l1) + 1;
  const auto l3 = twice.find('\n', l2) + 1;
  twice.replace(l2, l3 - l2, twice.substr(l1, l2 - l1));
  EXPECT_NE(refused(twice).find("repeated"), std::string::npos);
}

namespace {

// Writes every sample a run takes as one frame of a LAMMPS `dump custom`, as the
// cross-check's LAMMPS deck does.
class DumpWriter : public chute::RunObserver {
 public:
  explicit DumpWriter(const fs::path& file) : out_(file) {}
  void on_sample(const chute::Simulation& sim) override {
    const Particles& p = sim.particles();
    out_ << "ITEM: TIMESTEP\n" << sim.step_count() << "\nITEM: NUMBER OF ATOMS\n" << p.n
         << "\nITEM: BOX BOUNDS pp ff mm\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z vx vy vz omegax omegay omegaz radius\n";
    char buf[512];
    for (std::size_t i = 0; i < p.n; ++i) {
      std::snprintf(buf, sizeof buf, "%zu %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", i + 1,
                    i < p.n_frozen ? 2 : 1, p.x[i], p.y[i], p.z[i], p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i],
                    p.wz[i], p.radius[i]);
      out_ << buf;
    }
  }

 private:
  std::ofstream out_;
};

}  // namespace

// The cross-check measures LAMMPS' frames with our sampler: fed the frames of one of our own
// runs, it must give that run's own profiles, slab for slab.
TEST(LammpsFiles, FramesOfOurOwnRunMeasureAsTheRunItselfSampledThem) {
  chute::Spec spec = chute::testing::tiny_chute(1);  // a tiny pile, steady at once by a loose test
  spec.protocol.t_sample = 3.0;
  spec.sampling.dz = 0.5;
  spec.sampling.every = 20;
  chute::validate(spec);
  const fs::path dump = temp_dir("own_frames") / "frames.dump";
  chute::Run run(spec);
  chute::measure::ProfileSampler sampler(chute::measure::sampler_config(spec));
  nlohmann::json own;
  {
    DumpWriter writer(dump);
    run.add_observer(&sampler);
    run.add_observer(&writer);
    ASSERT_EQ(run.execute(), chute::Status::steady);
    own = chute::measure::profiles_json_value(sampler, spec, false);
  }
  const nlohmann::json measured = chute::bench::measure_frames(spec, -1, dump);
  EXPECT_EQ(measured["samples"], own["samples"]);
  ASSERT_GT(own["samples"].get<int>(), 10);
  const auto& a = own["profiles"];
  const auto& b = measured["profiles"];
  // the grid starts at the same base; its top follows the highest grain at the first sample
  const std::size_t nz = std::min(a["z"].size(), b["z"].size());
  ASSERT_GT(nz, 10u);
  std::size_t compared = 0;
  for (std::size_t k = 0; k < nz; ++k) {
    ASSERT_DOUBLE_EQ(a["z"][k].get<double>(), b["z"][k].get<double>());
    for (const char* f : {"nu", "vx", "Nc"}) {
      if (!a[f][k].is_number() || !b[f][k].is_number()) {
        EXPECT_EQ(a[f][k].is_number(), b[f][k].is_number()) << f << " at slab " << k;
        continue;
      }
      EXPECT_NEAR(a[f][k].get<double>(), b[f][k].get<double>(), 1e-12) << f << " at slab " << k;
      ++compared;
    }
  }
  EXPECT_GT(compared, 30u);
  EXPECT_THROW(chute::bench::measure_frames(spec, 1 << 30, dump), std::runtime_error) << "no frame after the step";
}

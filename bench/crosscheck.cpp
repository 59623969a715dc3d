// chute_crosscheck: the same chute run in LAMMPS, measured by our own sampler, so that the
// two engines can be compared profile by profile (bench/crosscheck.sh drives it).
//
//   chute_crosscheck prepare RESULT.json DIR
//       From a finished `chute run` result: its initial scene (rebuilt from the spec and
//       seed, the same grains, base and walls) as DIR/scene.data, and DIR/params.lmp with
//       the numerics and the protocol in steps: spin-up at theta_start for t_start, the
//       target angle until the time the run was declared steady, then its sampling period,
//       with a frame dumped every `sampling.every` steps. bench/lammps/in.crosscheck runs it.
//
//   chute_crosscheck measure RESULT.json DUMP -o OUT.json
//       Feeds the frames of LAMMPS' dump through the ProfileSampler exactly as a run feeds
//       its samples (same grid, blocks and estimators) and writes a result file with the
//       profiles and scalars, readable by `chute profiles` and `chute plot`.
//
// What cannot be the same: LAMMPS' damping (one gamma_n per pair style, so e_n is exact
// only for the reference pair; see lammps_io.hpp), and the flux through the periodic
// boundary, which the frames do not carry (q_star is null; q_star_integral, the volume
// flux summed over the slabs, is measured in both).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "chute/io/atomic_file.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec/spec.hpp"
#include "lammps_io.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "chute_crosscheck: " << why << "\n"
            << "usage: chute_crosscheck prepare RESULT.json DIR\n"
            << "       chute_crosscheck measure RESULT.json DUMP -o OUT.json\n";
  std::exit(2);
}

struct RunRecord {
  chute::Spec spec;
  double steady_at = 0;  ///< time the run entered its sampling period
};

RunRecord read_result(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  const json j = json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::runtime_error(file.string() + ": not a JSON object");
  if (!j.contains("spec") || !j["spec"].is_object()) throw std::runtime_error(file.string() + ": no spec");
  if (!j.contains("steady_at") || !j["steady_at"].is_number()) {
    throw std::runtime_error(file.string() + ": steady_at is not a number (the run never reached sampling)");
  }
  RunRecord r{chute::parse_stored_spec(j["spec"].dump()), j["steady_at"].get<double>()};
  chute::validate(r.spec);
  return r;
}

// The run's protocol in whole steps: what LAMMPS runs, and where its sampling begins.
struct ProtocolSteps {
  std::int64_t spinup, transient, sample;
};

ProtocolSteps protocol_steps(const RunRecord& run) {
  const chute::ProtocolSpec& pr = run.spec.protocol;
  const double dt = chute::time_step(run.spec);
  auto steps = [dt](double t) { return static_cast<std::int64_t>(std::llround(t / dt)); };
  return {steps(pr.t_start), steps(run.steady_at - pr.t_start), steps(pr.t_sample)};
}

void prepare(const fs::path& result, const fs::path& dir) {
  const RunRecord run = read_result(result);
  const chute::Spec& s = run.spec;
  const ProtocolSteps steps = protocol_steps(run);
  fs::create_directories(dir);
  const chute::ChuteScene scene = chute::build_chute(s);
  const fs::path data = dir / "scene.data";
  chute::bench::write_data(data, "chute crosscheck scene of " + s.name, scene.particles, chute::bench::bench_box(s));

  const chute::Vec3 g0 = chute::gravity_for(s.protocol.theta_start);
  std::ostringstream more;
  more.precision(17);
  more << "# the protocol of " << result.filename().string() << " in steps of dt\n"
       << "variable gx_start string " << g0.x << "\n"
       << "variable gz_start string " << g0.z << "\n"
       << "variable steps_spinup string " << steps.spinup << "\n"
       << "variable steps_transient string " << steps.transient << "\n"
       << "variable steps_sample string " << steps.sample << "\n"
       << "variable dump_every string " << s.sampling.every << "\n"
       << "variable dump_file string " << fs::absolute(dir / "frames.dump").string() << "\n";
  chute::bench::write_lammps_params(dir / "params.lmp", data, s, s.protocol.theta, more.str());
  std::printf("prepared %s: %zu grains (%zu frozen), dt = %.6g, %lld + %lld + %lld steps, a frame every %d\n",
              dir.c_str(), scene.particles.n, scene.particles.n_frozen, chute::time_step(s),
              static_cast<long long>(steps.spinup), static_cast<long long>(steps.transient),
              static_cast<long long>(steps.sample), s.sampling.every);
}

void measure(const fs::path& result, const fs::path& dump, const fs::path& out) {
  const RunRecord run = read_result(result);
  const chute::Spec& s = run.spec;
  const ProtocolSteps steps = protocol_steps(run);
  const json profiles = chute::bench::measure_frames(s, steps.spinup + steps.transient, dump);

  json j;
  j["name"] = s.name + " (LAMMPS)";
  j["engine"] = "lammps";
  j["spec"] = json::parse(chute::spec_to_json(s));
  j["status"] = "steady";
  j["phase"] = "done";
  j["steady_at"] = run.steady_at;
  j.update(profiles);  // with "samples", the frames used
  chute::write_file_atomically(out, j.dump(1) + "\n");
  std::printf("measured %lld frames of %s into %s\n", profiles["samples"].get<long long>(), dump.c_str(), out.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) usage("no command");
  const std::string cmd = argv[1];
  try {
    if (cmd == "prepare") {
      if (argc != 4) usage("prepare needs RESULT.json DIR");
      prepare(argv[2], argv[3]);
    } else if (cmd == "measure") {
      if (argc != 6 || std::string(argv[4]) != "-o") usage("measure needs RESULT.json DUMP -o OUT.json");
      measure(argv[2], argv[3], argv[5]);
    } else {
      usage("unknown command " + cmd);
    }
  } catch (const std::exception& e) {
    std::cerr << "chute_crosscheck: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

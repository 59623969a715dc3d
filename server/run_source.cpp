#include "server/run_source.hpp"

#include "chute/io/checkpoint.hpp"

namespace chute::server {

namespace fs = std::filesystem;

OpenedRun open_run(const Spec& spec, const fs::path& job_dir) {
  Resumed r = open_or_resume(spec, job_dir);
  OpenedRun o;
  o.run = std::move(r.run);
  if (!r.path.empty()) {
    o.restored_from = CheckpointRef{r.path.filename().string(), r.checkpoint.state.step, r.checkpoint.state.time,
                                    r.checkpoint.digest};
  }
  for (const Rejected& rej : r.rejected) o.rejected.emplace_back(rej.path.filename().string(), rej.reason);
  return o;
}

Status execute_checkpointed(Run& run, const fs::path& job_dir, const std::atomic<bool>* stop,
                            const std::function<void(const CheckpointNote&)>& on_note) {
  Checkpointer ck(run, CheckpointOptions::from_spec(run.spec(), job_dir));
  ck.set_event_handler([&](const CheckpointEvent& e) {
    CheckpointNote n{CheckpointNote::Kind::written, CheckpointRef{e.path.filename().string(), 0, 0, ""}, e.detail};
    switch (e.kind) {
      case CheckpointEvent::Kind::written:
        n.ref.step = e.info.step;
        n.ref.t = e.info.time;
        n.ref.checksum = e.info.digest;
        break;
      case CheckpointEvent::Kind::removed: n.kind = CheckpointNote::Kind::removed; break;
      case CheckpointEvent::Kind::failed: n.kind = CheckpointNote::Kind::failed; break;
    }
    on_note(n);
  });
  return run.execute(stop);
}

std::optional<std::string> checkpoint_problem(const fs::path& path) {
  try {
    read_checkpoint(path);
    return std::nullopt;
  } catch (const CheckpointError& e) {
    return std::string(e.what());
  }
}

std::vector<std::string> checkpoint_files(const fs::path& job_dir) {
  std::vector<std::string> out;
  for (const fs::path& p : list_checkpoints(job_dir)) out.push_back(p.filename().string());
  return out;
}

std::optional<CheckpointRef> checkpoint_ref(const fs::path& path) {
  try {
    const Checkpoint ck = read_checkpoint(path);
    return CheckpointRef{path.filename().string(), ck.state.step, ck.state.time, ck.digest};
  } catch (const CheckpointError&) {
    return std::nullopt;
  }
}

bool checkpointing_available() { return true; }

}  // namespace chute::server

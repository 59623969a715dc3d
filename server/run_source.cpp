#include "server/run_source.hpp"

namespace chute::server {

OpenedRun open_run(const Spec& spec, const std::filesystem::path&) {
  OpenedRun o;
  o.run = std::make_unique<Run>(spec);
  return o;
}

std::unique_ptr<RunObserver> make_checkpointer(Run&, const std::filesystem::path&, CheckpointCallback) {
  return nullptr;
}

std::optional<CheckpointRef> write_final_checkpoint(Run&, const std::filesystem::path&) { return std::nullopt; }

bool checkpointing_available() { return false; }

}  // namespace chute::server

#pragma once
// An event store in memory, for tests and as the reference behaviour of the interface.
#include <map>
#include <mutex>

#include "server/event_store.hpp"

namespace chute::server {

class MemoryEventStore : public EventStore {
 public:
  std::vector<Event> append(const std::string& stream, std::int64_t expected_version,
                            const std::vector<NewEvent>& events) override;
  std::vector<Event> read_stream(const std::string& stream, std::int64_t after_version = 0,
                                 std::size_t limit = kNoLimit) override;
  std::vector<Event> read_all(std::int64_t after_position = 0, std::size_t limit = kNoLimit) override;
  std::int64_t stream_version(const std::string& stream) override;

 private:
  std::mutex mu_;
  std::vector<Event> log_;                               // in position order
  std::map<std::string, std::vector<std::size_t>> streams_;  // indices into log_
};

}  // namespace chute::server

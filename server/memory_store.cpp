#include "server/memory_store.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>

namespace chute::server {

std::vector<Event> MemoryEventStore::append(const std::string& stream, std::int64_t expected_version,
                                            const std::vector<NewEvent>& events) {
  if (events.empty()) throw StoreError("event store: append of no events to " + stream);
  for (const NewEvent& e : events) {
    if (!nlohmann::json::accept(e.data)) throw StoreError("event store: rejected event '" + e.type + "': data is not JSON");
  }
  std::lock_guard lock(mu_);
  auto& idx = streams_[stream];
  const auto actual = static_cast<std::int64_t>(idx.size());
  if (actual != expected_version) throw VersionConflict(stream, expected_version, actual);
  const std::string now = utc_now_iso8601();
  std::vector<Event> stored;
  std::int64_t v = actual;
  for (const NewEvent& e : events) {
    idx.push_back(log_.size());
    log_.push_back(Event{static_cast<std::int64_t>(log_.size()) + 1, stream, ++v, e.type, e.data, now});
    stored.push_back(log_.back());
  }
  return stored;
}

std::vector<Event> MemoryEventStore::read_stream(const std::string& stream, std::int64_t after_version,
                                                 std::size_t limit) {
  std::lock_guard lock(mu_);
  std::vector<Event> out;
  auto it = streams_.find(stream);
  if (it == streams_.end()) return out;
  const auto& idx = it->second;
  for (std::size_t k = static_cast<std::size_t>(std::max<std::int64_t>(after_version, 0));
       k < idx.size() && out.size() < limit; ++k) {
    out.push_back(log_[idx[k]]);
  }
  return out;
}

std::vector<Event> MemoryEventStore::read_all(std::int64_t after_position, std::size_t limit) {
  std::lock_guard lock(mu_);
  std::vector<Event> out;
  for (std::size_t k = static_cast<std::size_t>(std::max<std::int64_t>(after_position, 0));
       k < log_.size() && out.size() < limit; ++k) {
    out.push_back(log_[k]);
  }
  return out;
}

std::int64_t MemoryEventStore::stream_version(const std::string& stream) {
  std::lock_guard lock(mu_);
  auto it = streams_.find(stream);
  return it == streams_.end() ? 0 : static_cast<std::int64_t>(it->second.size());
}

}  // namespace chute::server

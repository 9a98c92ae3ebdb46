#pragma once
// Per-writer pinning without DDS-Security (docs/security.md): the first
// writer heard for a key holds it; another writer's messages for that key
// are refused until the holder has said its last word (a STOPPING status)
// or has been silent for `hold` (received clock). So while a camera node
// is alive, a second publisher on its channel or under its status key is
// refused; a restarted node (a new writer) is taken at once after a clean
// stop and `hold` after a crash. Writer 0 (unknown) holds nothing and is
// taken as any other. No DDS, no clock: callers pass the receive time.
// Callers admit only keys they know (a site's cameras), so it stays small.
#include <cstdint>
#include <map>
#include <string>

#include "panoptes/common/time.hpp"

namespace panoptes {

class WriterHold {
 public:
  explicit WriterHold(Nanos hold_ns) : hold_ns_(hold_ns) {}

  // True when `writer`'s message for `key`, received at `now_ns`, is taken;
  // `last`: the writer says it stops (its key is free after this one).
  bool admit(const std::string& key, std::uint64_t writer, Nanos now_ns, bool last = false) {
    if (writer == 0) return true;
    auto [h, fresh] = holders_.try_emplace(key, Holder{writer, now_ns, false});
    if (!fresh && h->second.writer != writer) {
      if (!h->second.stopped && now_ns - h->second.last_ns < hold_ns_) return false;
      h->second = Holder{writer, now_ns, false};  // the holder stopped or went silent: a restart
    }
    h->second.last_ns = now_ns;
    h->second.stopped = last;
    return true;
  }
  // The writer that holds `key` (0: none yet).
  std::uint64_t holder(const std::string& key) const {
    const auto it = holders_.find(key);
    return it == holders_.end() ? 0 : it->second.writer;
  }

 private:
  struct Holder {
    std::uint64_t writer = 0;
    Nanos last_ns = 0;
    bool stopped = false;
  };
  Nanos hold_ns_;
  std::map<std::string, Holder> holders_;
};

}  // namespace panoptes

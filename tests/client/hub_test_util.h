// Waiting on a TileHub's events, shared by the hub's tests and the server
// link's tests (both drive a real hub over loopback sockets).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <vector>

#include "client/tile_hub.h"

namespace tessera::client::test {

// Collects the hub's events until one satisfies `wanted` (returned; the
// events before it are dropped) or `timeout` passes (returns an event with
// tile -1).
inline HubEvent waitForEvent(TileHub& hub, const std::function<bool(const HubEvent&)>& wanted,
                             std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::vector<HubEvent> events;
  while (std::chrono::steady_clock::now() < deadline) {
    events.clear();
    hub.waitEvents(events, std::chrono::milliseconds(20));
    for (HubEvent& event : events) {
      if (wanted(event)) return event;
    }
  }
  return HubEvent{};
}

// The next event of `kind` from `tile`, or an event with tile -1 after
// `timeout`.
inline HubEvent waitForEvent(TileHub& hub, HubEvent::Kind kind, int tile, std::chrono::milliseconds timeout) {
  return waitForEvent(
      hub, [&](const HubEvent& event) { return event.kind == kind && event.tile == tile; }, timeout);
}

}  // namespace tessera::client::test

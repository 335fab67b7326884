// The out-of-core tile renderer (dataset_tile.h). Cost per frame: the
// selection (O(nodes visited)), one upload pass bounded by its byte budget,
// the draws, and for cPLP one batch of box tests per box_batch front nodes,
// two batches in flight so the CPU never waits on one result.
#include "server/dataset_tile.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <span>
#include <thread>
#include <unordered_map>
#include <unordered_set>

#include "common/clock.h"
#include "dataset/dataset_reader.h"
#include "ooc/geometry_cache.h"
#include "ooc/geometry_fetcher.h"
#include "render/node_renderer.h"

namespace tessera {
namespace {

using Clock = std::chrono::steady_clock;

// The cache's key for a renderer key: one 64-bit value per (node, level).
std::uint64_t packed(NodeKey k) { return ooc::LevelKey{k.node, k.level}.packed(); }

std::string mib(std::uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.0f MiB", static_cast<double>(bytes) / (1 << 20));
  return text;
}

// Frames over which the automatic occlusion choice is measured.
constexpr int kOcclusionProbeFrames = 24;
// Occlusion tests stay on when they cull at least this share of the nodes
// they test (fewer: the tests cost more than the triangles they save).
constexpr double kOcclusionKeepShare = 0.05;
// The longest a frame with nothing drawable waits for its first geometry.
constexpr double kColdStartWaitMs = 10000.0;

// What the attempts at one frame add up; the frame's statistics come from it.
struct FrameTally {
  std::uint64_t triangles = 0;  // of the last attempt
  std::uint32_t nodes_drawn = 0;
  double visibility_ms = 0, fetch_wait_ms = 0, upload_ms = 0, draw_ms = 0;
};

}  // namespace

struct DatasetTile::Impl {
  DatasetTileSettings settings;
  dataset::DatasetReader reader;
  std::unique_ptr<ooc::GeometryCache> cache;
  std::unique_ptr<ooc::GeometryFetcher> fetcher;
  NodeRenderer renderer;
  BoxVisibilityTester tester;
  std::unique_ptr<selection::Selector> selector;
  selection::SelectionSettings selection;
  std::string choices;

  // GPU residency: the frame each level was last drawn or uploaded in.
  std::unordered_map<std::uint64_t, std::uint64_t> gpu_last_used;
  std::uint64_t frame = 0;
  std::uint64_t frame_upload_bytes = 0;  // this frame's, against upload_bytes_per_frame
  // Levels being uploaded or waiting for arena space, with the pins that keep
  // their decoded geometry alive until then.
  std::deque<std::pair<NodeKey, std::shared_ptr<const dataset::NodeGeometry>>> waiting_for_space;
  // Stall draws put off to the end of the frame: a visible node whose wanted
  // level is not resident, drawn after its level had the frame's remaining
  // time to arrive (drawDeferred), else at the coarser level it fell back to.
  bool may_defer = false;        // this attempt has time to wait in
  double attempt_draw_ms = 0.0;  // draw time of the attempt so far (drawOnce resets it)
  std::vector<selection::DrawItem> deferred;
  std::unordered_set<std::uint64_t> late_keys;  // wanted levels drawn late this attempt

  // Automatic occlusion choice.
  bool occlusion_probe = false;
  std::uint64_t probe_tests = 0, probe_culled = 0;
  int probe_frames = 0;
  // Normal cones under the back-face probe: what they kept out of the main
  // pass over the first kOcclusionProbeFrames frames, reported once.
  int cone_frames = 0;
  std::uint64_t cone_triangles = 0, cone_drawn_triangles = 0;

  // Look-ahead thread (prefetch): the render loop posts the cameras it drew.
  std::thread lookahead;
  std::mutex lookahead_mutex;
  std::condition_variable lookahead_cv;
  bool lookahead_stop = false;
  bool lookahead_new = false;
  selection::CameraPredictor predictor;  // guarded by lookahead_mutex
  selection::SelectionView last_view;    // guarded by lookahead_mutex
  // Levels in the arena (drawable or uploading), for the look-ahead thread.
  std::mutex gpu_set_mutex;
  std::unordered_set<std::uint64_t> gpu_set;

  bool lodFitsEverything(std::string& why) const;
  // What settings.cone_culling comes to for this dataset and back-face mode.
  enum class ConeChoice { kNone, kCull, kMainPassOnly };
  ConeChoice chooseCones(std::string& why) const;
  void uploadGeometry(NodeKey key, std::shared_ptr<const dataset::NodeGeometry> geometry);
  void releaseLeastRecent(std::uint64_t needed_bytes);
  void takeArrivals();
  void uploadPinned(ooc::GeometryPin pin);
  // Uploads every level the fetch threads delivered, waiting up to `wait` for
  // the first; the keys of those that came bad or refused go to `failed` when
  // given. Returns how many results came, uploaded or not.
  std::size_t uploadFetched(std::chrono::microseconds wait = std::chrono::microseconds(0),
                            std::unordered_set<std::uint64_t>* failed = nullptr);
  void requestMissing(std::size_t& handled);
  void runSelection(const selection::SelectionView& view);
  void drawRange(std::size_t& drawn, FrameTally& out);
  void drawItems(std::span<const selection::DrawItem> items, FrameTally& out);
  // With may_defer: adds the selection's undrawn wanted draws to the
  // deferred ones, waits for their wanted levels until the wait limit or,
  // under a cap, until the end of the slack less the time they take to draw,
  // then draws each at its wanted level if it came, else at its fallback
  // (undrawn ones: not at all). Returns how many got their wanted level
  // (stalls avoided).
  std::size_t drawDeferred(Clock::time_point wait_limit, Clock::time_point frame_end, FrameTally& out);
  // The selection's residency test: a level in the arena, or one the CPU
  // cache holds, uploaded now within the frame's upload budget so that it is
  // drawn in this frame (during the box tests an upload makes llvmpipe
  // finish the draws queued before it, which the next test result waits for
  // anyway). Levels it answers yes for stay in the arena until the frame ends.
  bool makeResident(NodeKey key);
  // Selection (with its uploads of CPU-cache hits), the draws and the cPLP
  // tests of one attempt at the frame; true when box tests ran.
  bool drawOnce(const selection::SelectionView& view, FrameTally& out);
  // The wanted levels this attempt drew coarser or not at all, less those
  // drawn late: now resident (a redraw would draw them), or still to come
  // (not marked bad, not waiting for arena space).
  struct Misses {
    std::size_t arrived = 0, waitable = 0;
  };
  Misses missesLeft() const;
  // A level not resident that may still arrive this frame: not marked bad,
  // not waiting for arena space.
  bool mayStillArrive(NodeKey key) const;
  void lookaheadLoop();
  void markGpu(NodeKey key, bool present);
};

DatasetTile::Impl::ConeChoice DatasetTile::Impl::chooseCones(std::string& why) const {
  const dataset::Hierarchy& h = reader.hierarchy();
  std::size_t leaves = 0, narrow = 0;
  for (const dataset::NodeRecord& n : h.nodes) {
    if (n.child_count != 0 || n.level_count == 0) continue;
    ++leaves;
    if (n.cone_cos > 0.0f) ++narrow;
  }
  const std::string count = std::to_string(narrow) + " of " + std::to_string(leaves) +
                            " leaves have a normal cone under 90 degrees";
  switch (settings.cone_culling) {
    case AutoSwitch::kOn:
      why = "on: as asked (one-sided data; " + count + ")";
      return ConeChoice::kCull;
    case AutoSwitch::kOff:
      why = "off: as asked";
      return ConeChoice::kNone;
    case AutoSwitch::kAuto:
      break;
  }
  if (narrow == 0) {
    why = "off: none of the " + std::to_string(leaves) + " leaves has a normal cone under 90 degrees";
    return ConeChoice::kNone;
  }
  switch (settings.back_faces) {
    case BackFaces::kDraw:
      why = "off: back faces are drawn (" + count + ")";
      return ConeChoice::kNone;
    case BackFaces::kCull:
      why = "on: back faces are culled, so a leaf facing away draws nothing (" + count + ")";
      return ConeChoice::kCull;
    case BackFaces::kAuto:
      break;
  }
  why = "with the back-face probe: leaves facing away skip the main pass, which culls back faces, and stay in "
        "the back pass (" + count + ")";
  return ConeChoice::kMainPassOnly;
}

bool DatasetTile::Impl::lodFitsEverything(std::string& why) const {
  const dataset::Hierarchy& h = reader.hierarchy();
  std::uint64_t bytes = 0;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    if (h.nodes[n].child_count == 0 && h.nodes[n].level_count > 0) bytes += ooc::residentChargeBytes(h, {n, 0});
  }
  const bool fits = bytes <= settings.cache_bytes && bytes <= settings.gpu_bytes &&
                    (settings.triangle_budget == 0 || h.total_triangles <= settings.triangle_budget);
  why = "the finest levels (" + std::to_string(h.total_triangles) + " triangles, " + mib(bytes) +
        " decoded) " + (fits ? "fit" : "do not fit") + " the cache (" + mib(settings.cache_bytes) + ") and arena (" +
        mib(settings.gpu_bytes) + ")";
  return fits;
}

void DatasetTile::Impl::markGpu(NodeKey key, bool present) {
  std::lock_guard<std::mutex> lock(gpu_set_mutex);
  if (present) {
    gpu_set.insert(packed(key));
  } else {
    gpu_set.erase(packed(key));
  }
}

// Frees arena space, least recently drawn first, never a level of this frame.
void DatasetTile::Impl::releaseLeastRecent(std::uint64_t needed_bytes) {
  std::vector<std::pair<std::uint64_t, std::uint64_t>> candidates;  // (last used, key)
  for (const auto& [key, used] : gpu_last_used) {
    if (used < frame) candidates.emplace_back(used, key);
  }
  std::sort(candidates.begin(), candidates.end());
  for (const auto& [used, key] : candidates) {
    if (renderer.largestFreeBytes() >= needed_bytes) break;
    const NodeKey k{static_cast<std::uint32_t>(key >> 32), static_cast<std::uint32_t>(key & 0xffffffffu)};
    renderer.release(k);
    gpu_last_used.erase(key);
    markGpu(k, false);
  }
}

void DatasetTile::Impl::uploadGeometry(NodeKey key, std::shared_ptr<const dataset::NodeGeometry> geometry) {
  const dataset::NodeRecord& r = reader.hierarchy().nodes[key.node];
  UploadResult result = renderer.upload(key, r.origin, geometry);
  if (result == UploadResult::kNoSpace) {
    const std::uint64_t need = 20 * geometry->vertexCount() + 4 * geometry->indices.size() + 20;
    releaseLeastRecent(need);
    result = renderer.upload(key, r.origin, geometry);
  }
  if (result == UploadResult::kQueued || result == UploadResult::kAlreadyPresent) {
    gpu_last_used[packed(key)] = frame;
    markGpu(key, true);
  } else if (result == UploadResult::kNoSpace) {
    waiting_for_space.emplace_back(key, std::move(geometry));  // everything in the arena is drawn this frame
  } else if (result == UploadResult::kTooLarge) {
    std::fprintf(stderr, "dataset tile: node %u level %u is larger than the GPU arena (%s); not drawn\n", key.node,
                 key.level, mib(settings.gpu_bytes).c_str());
  }
}

// Uploads a pinned level; the pin lives until the upload is complete.
void DatasetTile::Impl::uploadPinned(ooc::GeometryPin pin) {
  const ooc::LevelKey key = pin.key();
  auto holder = std::make_shared<ooc::GeometryPin>(std::move(pin));
  uploadGeometry({key.node, key.level}, std::shared_ptr<const dataset::NodeGeometry>(holder, &holder->geometry()));
}

std::size_t DatasetTile::Impl::uploadFetched(std::chrono::microseconds wait,
                                             std::unordered_set<std::uint64_t>* failed) {
  std::vector<ooc::FetchResult> results;
  fetcher->poll(results, wait);  // counts the time it blocks as fetch wait
  for (ooc::FetchResult& r : results) {
    if (r.status == ooc::FetchStatus::Ready) {
      uploadPinned(std::move(r.pin));
    } else if (failed) {  // bad or refused: logged by the fetcher, drawn coarser
      failed->insert(r.key.packed());
    }
  }
  return results.size();
}

void DatasetTile::Impl::takeArrivals() {
  // Levels that waited for arena space get the first chance.
  std::deque<std::pair<NodeKey, std::shared_ptr<const dataset::NodeGeometry>>> waiting;
  waiting.swap(waiting_for_space);
  for (auto& [key, geometry] : waiting) uploadGeometry(key, std::move(geometry));
  uploadFetched();
}

// Fetches what the selection wanted and was not drawable: a CPU-cache hit
// (one the frame's upload budget left out) is queued for upload, a miss is
// read by the fetch threads.
void DatasetTile::Impl::requestMissing(std::size_t& handled) {
  const auto& requests = selector->fetchRequests();
  for (; handled < requests.size(); ++handled) {
    const NodeKey key{requests[handled].node, static_cast<std::uint32_t>(requests[handled].level)};
    if (renderer.isPresent(key)) continue;  // uploading
    const ooc::LevelKey lk{key.node, key.level};
    if (ooc::GeometryPin pin = cache->tryPin(lk)) {
      uploadPinned(std::move(pin));
    } else {
      fetcher->request(lk, ooc::Priority::Demand);
    }
  }
}

void DatasetTile::Impl::runSelection(const selection::SelectionView& view) {
  selector->begin(view, selection, [this](std::uint32_t node, int level) {
    return makeResident({node, static_cast<std::uint32_t>(level)});
  });
}

void DatasetTile::Impl::drawRange(std::size_t& drawn, FrameTally& out) {
  const auto& draws = selector->draws();
  if (drawn >= draws.size()) return;
  const std::size_t first = drawn;
  drawn = draws.size();
  if (!may_defer) {
    drawItems(std::span(draws).subspan(first), out);
    return;
  }
  std::vector<selection::DrawItem> now;
  now.reserve(drawn - first);
  for (std::size_t i = first; i < drawn; ++i) {
    const selection::DrawItem& d = draws[i];
    // A coarser level of the same node can wait for the wanted one; an
    // ancestor standing in for a subtree cannot (the subtree's nodes may be
    // drawn as they arrive).
    const bool stalled = d.node == d.wanted_node && d.level != d.wanted_level;
    (stalled ? deferred : now).push_back(d);
  }
  drawItems(now, out);
}

void DatasetTile::Impl::drawItems(std::span<const selection::DrawItem> items, FrameTally& out) {
  if (items.empty()) return;
  std::vector<NodeKey> keys, away;
  keys.reserve(items.size());
  for (const selection::DrawItem& d : items) {
    // Kept in the arena this frame by makeResident, which said yes for it.
    (d.cone_away ? away : keys).push_back({d.node, static_cast<std::uint32_t>(d.level)});
  }
  const NodeDrawStats ds = renderer.draw(keys);
  renderer.coverInBackPass(away);
  out.triangles += ds.triangles;
  out.nodes_drawn += ds.levels_drawn;
  out.draw_ms += ds.draw_ms;
  attempt_draw_ms += ds.draw_ms;
}

std::size_t DatasetTile::Impl::drawDeferred(Clock::time_point wait_limit, Clock::time_point frame_end,
                                            FrameTally& out) {
  if (!may_defer) return 0;
  const auto& undrawn = selector->undrawn();
  deferred.insert(deferred.end(), undrawn.begin(), undrawn.end());
  if (deferred.empty()) return 0;
  const auto wantedKey = [](const selection::DrawItem& d) {
    return NodeKey{d.wanted_node, static_cast<std::uint32_t>(d.wanted_level)};
  };
  // Under a cap, the wait ends in time to draw them: twice what their
  // triangles cost at this frame's rate so far.
  std::uint64_t wanted_triangles = 0;
  for (const selection::DrawItem& d : deferred) {
    wanted_triangles += reader.hierarchy().nodes[d.wanted_node].levels[d.wanted_level].triangle_count;
  }
  const double draw_ms = out.triangles ? attempt_draw_ms * static_cast<double>(wanted_triangles) /
                                             static_cast<double>(out.triangles)
                                       : 0.0;
  const Clock::time_point deadline = std::max(
      wait_limit, frame_end - std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double, std::milli>(2.0 * draw_ms)));
  std::unordered_set<std::uint64_t> failed;  // bad or refused this frame: drawn as they are
  // Wanted levels queued for upload in an earlier frame are this frame's
  // now, so that no upload during the wait releases them.
  for (const selection::DrawItem& d : deferred) {
    const NodeKey k = wantedKey(d);
    if (renderer.isPresent(k)) gpu_last_used[packed(k)] = frame;
  }
  for (;;) {
    frame_upload_bytes += renderer.pumpUploads(0).bytes;
    std::size_t waitable = 0;
    for (const selection::DrawItem& d : deferred) {
      const NodeKey k = wantedKey(d);
      if (!renderer.isResident(k) && !failed.count(packed(k)) && mayStillArrive(k)) ++waitable;
    }
    const auto now = Clock::now();
    if (waitable == 0 || now >= deadline) break;
    const std::size_t came = uploadFetched(
        std::chrono::duration_cast<std::chrono::microseconds>(
            std::min<Clock::duration>(deadline - now, std::chrono::milliseconds(20))),
        &failed);
    if (came == 0 && !fetcher->awaitingResults()) break;  // nothing more will come
  }
  std::size_t avoided = 0;
  std::vector<selection::DrawItem> items;
  items.reserve(deferred.size());
  for (selection::DrawItem& d : deferred) {
    const NodeKey k = wantedKey(d);
    if (renderer.isResident(k)) {
      gpu_last_used[packed(k)] = frame;
      late_keys.insert(packed(k));
      d.node = d.wanted_node;
      d.level = d.wanted_level;
      ++avoided;
    } else if (d.level == d.wanted_level) {
      continue;  // undrawn: nothing stands in for it
    }  // else the fallback, which makeResident kept in the arena
    items.push_back(d);
  }
  drawItems(items, out);
  deferred.clear();
  return avoided;
}

bool DatasetTile::Impl::makeResident(NodeKey key) {
  if (!renderer.isResident(key)) {
    const std::uint64_t budget = settings.upload_bytes_per_frame;
    if (renderer.isPresent(key) || (budget != 0 && frame_upload_bytes >= budget)) return false;
    ooc::GeometryPin pin = cache->tryPin({key.node, key.level});
    if (!pin) return false;
    uploadPinned(std::move(pin));
    frame_upload_bytes += renderer.pumpUploads(budget == 0 ? 0 : budget - frame_upload_bytes).bytes;
    if (!renderer.isResident(key)) return false;
  }
  gpu_last_used[packed(key)] = frame;
  return true;
}

bool DatasetTile::Impl::drawOnce(const selection::SelectionView& view, FrameTally& out) {
  out.triangles = 0;
  out.nodes_drawn = 0;
  attempt_draw_ms = 0.0;
  const auto t_select = Clock::now();
  runSelection(view);
  std::size_t handled = 0;
  requestMissing(handled);
  out.visibility_ms += msSince(t_select);

  renderer.beginFrame(view.camera, view.frustum);
  deferred.clear();
  late_keys.clear();
  std::size_t drawn = 0;
  drawRange(drawn, out);
  if (selector->done()) return false;

  // cPLP: test the rest of the front against the depth drawn so far, two
  // batches in flight, drawing what each batch finds visible.
  const auto t_tests = Clock::now();
  struct InFlight {
    selection::OcclusionBatch batch;
    BoxVisibilityTester::Ticket ticket;
  };
  std::deque<InFlight> flight;
  std::vector<Box3> boxes;
  std::vector<std::uint8_t> flags;
  std::vector<std::uint32_t> visible;
  bool front_empty = false;
  const auto submitNext = [&] {
    selection::OcclusionBatch b = selector->takeBatch(settings.box_batch);
    drawRange(drawn, out);  // taking a batch may add draws (nodes at the near plane)
    if (b.candidates.empty()) {
      front_empty = b.id == 0;
      if (b.id != 0) selector->submitBatch(b, {});
      return;
    }
    boxes.clear();
    for (const auto& c : b.candidates) boxes.push_back(c.box);
    const auto ticket = tester.submit(settings.box_test, renderer.target(), view.camera, view.frustum, boxes);
    flight.push_back({std::move(b), ticket});
  };
  while (!selector->done()) {
    while (!front_empty && flight.size() < 2) {
      const std::size_t before = flight.size();
      submitNext();
      if (flight.size() == before) break;
    }
    if (flight.empty()) {
      if (front_empty) break;
      continue;
    }
    InFlight f = std::move(flight.front());
    flight.pop_front();
    tester.wait(f.ticket, flags);
    visible.assign(flags.begin(), flags.end());
    selector->submitBatch(f.batch, visible);
    drawRange(drawn, out);
    front_empty = false;  // visible nodes may have refined into new front entries
  }
  requestMissing(handled);
  out.visibility_ms += msSince(t_tests);
  return true;
}

bool DatasetTile::Impl::mayStillArrive(NodeKey key) const {
  if (cache->isBad({key.node, key.level})) return false;
  for (const auto& w : waiting_for_space) {
    if (w.first == key) return false;
  }
  return true;
}

DatasetTile::Impl::Misses DatasetTile::Impl::missesLeft() const {
  Misses m;
  for (const selection::FetchRequest& r : selector->fetchRequests()) {
    const NodeKey key{r.node, static_cast<std::uint32_t>(r.level)};
    if (late_keys.count(packed(key))) continue;
    if (renderer.isResident(key)) {
      ++m.arrived;
      continue;
    }
    if (mayStillArrive(key)) ++m.waitable;
  }
  return m;
}

void DatasetTile::Impl::lookaheadLoop() {
  selection::Selector ahead(reader.hierarchy());
  selection::SelectionSettings s = selection;
  // What would be seen, without image-space tests. cPLP's budget only
  // seeds its tests and it draws everything they find, so prefetching for
  // it looks at the whole front, most likely visible first.
  if (s.visibility == selection::VisibilityMode::kConservative) s.triangle_budget = 0;
  s.visibility = selection::VisibilityMode::kApproximate;
  const auto resident = [this](std::uint32_t node, int level) {
    const ooc::LevelKey key{node, static_cast<std::uint32_t>(level)};
    if (cache->isResident(key)) return true;
    std::lock_guard<std::mutex> lock(gpu_set_mutex);
    return gpu_set.count(key.packed()) > 0;
  };
  std::vector<ooc::LevelKey> keys;
  std::unordered_set<std::uint64_t> seen;
  for (;;) {
    std::vector<selection::CameraSample> predicted;
    selection::SelectionView view;
    {
      std::unique_lock<std::mutex> lock(lookahead_mutex);
      lookahead_cv.wait(lock, [&] { return lookahead_stop || lookahead_new; });
      if (lookahead_stop) return;
      lookahead_new = false;
      predicted = predictor.predict(settings.predictor, settings.prefetch_frames_ahead);
      view = last_view;
    }
    keys.clear();
    seen.clear();
    for (const selection::CameraSample& sample : predicted) {
      view.camera = sample.camera;
      ahead.begin(view, s, resident);
      for (const selection::FetchRequest& r : ahead.fetchRequests()) {
        const ooc::LevelKey key{r.node, static_cast<std::uint32_t>(r.level)};
        if (seen.insert(key.packed()).second) keys.push_back(key);
      }
    }
    fetcher->replacePrefetches(keys);
  }
}

DatasetTile::DatasetTile() : impl_(std::make_unique<Impl>()) {}

DatasetTile::~DatasetTile() {
  Impl& m = *impl_;
  if (m.lookahead.joinable()) {
    {
      std::lock_guard<std::mutex> lock(m.lookahead_mutex);
      m.lookahead_stop = true;
    }
    m.lookahead_cv.notify_all();
    m.lookahead.join();
  }
  m.waiting_for_space.clear();
  if (m.fetcher) m.fetcher->stop();
  m.renderer.releaseAll();  // drops the pins of levels still uploading
  m.fetcher.reset();
  m.cache.reset();
}

bool DatasetTile::init(const DatasetTileSettings& settings, int width_px, int height_px, std::string& error) {
  Impl& m = *impl_;
  m.settings = settings;
  if (!m.reader.open(settings.dataset_dir, error)) return false;
  const dataset::Hierarchy& h = m.reader.hierarchy();
  ooc::CacheSettings cs;
  cs.budget_bytes = settings.cache_bytes;
  m.cache = std::make_unique<ooc::GeometryCache>(cs);
  ooc::FetcherSettings fs;
  fs.fetch_threads = std::max(1u, settings.fetch_threads);
  fs.prefetch_bytes_per_frame = settings.prefetch_bytes_per_frame;
  m.fetcher = std::make_unique<ooc::GeometryFetcher>(m.reader, *m.cache, fs);
  NodeRendererSettings rs;
  rs.arena_bytes = settings.gpu_bytes;
  rs.upload_budget_bytes_per_frame = settings.upload_bytes_per_frame;
  rs.back_faces = settings.back_faces;
  if (!m.renderer.init(width_px, height_px, rs, error)) return false;
  if (!m.tester.init(error)) return false;
  m.selector = std::make_unique<selection::Selector>(h);

  selection::SelectionSettings& s = m.selection;
  s.threshold_px = settings.threshold_px;
  s.triangle_budget = settings.triangle_budget;
  s.coarse_share = settings.coarse_share;
  s.stop_at_budget = settings.stop_at_budget;
  std::string cone_why;
  const Impl::ConeChoice cone = m.chooseCones(cone_why);
  s.cone_culling = cone == Impl::ConeChoice::kCull;
  s.cone_marking = cone == Impl::ConeChoice::kMainPassOnly;
  std::string why;
  const bool fits = m.lodFitsEverything(why);
  s.lod = settings.lod == AutoSwitch::kOn || (settings.lod == AutoSwitch::kAuto && !fits);
  m.choices += std::string("levels of detail ") + (s.lod ? "on" : "off") + ": " +
               (settings.lod == AutoSwitch::kAuto ? why : "as asked") +
               (s.lod ? ", error bound " + std::to_string(settings.threshold_px) + " px" : "") + "\n";
  if (settings.approximate_only) {
    s.visibility = selection::VisibilityMode::kApproximate;
    char share[32];
    std::snprintf(share, sizeof share, "%.2f", settings.coarse_share);
    m.choices += "visibility approximate (PLP, triangle budget " + std::to_string(settings.triangle_budget) +
                 ", a share of " + share + " of it for the coarsest levels of what the rest leaves out): as "
                 "asked; occlusion is estimated, not tested\n";
    if (settings.stop_at_budget) {
      m.choices += "front: in mean ray contribution order, stopped at the first node over the budget "
                   "(--inject-weak-front stop, a testing aid)\n";
    }
  } else if (settings.occlusion == AutoSwitch::kOff) {
    s.visibility = selection::VisibilityMode::kAll;
    m.choices += "visibility: frustum culling only, as asked\n";
  } else {
    s.visibility = selection::VisibilityMode::kConservative;
    if (s.triangle_budget == 0) s.triangle_budget = settings.cplp_seed_triangles;
    m.occlusion_probe = settings.occlusion == AutoSwitch::kAuto;
    m.choices += std::string("visibility conservative (cPLP: ") + std::to_string(s.triangle_budget) +
                 " triangles by priority, then " + boxTestMethodName(settings.box_test) + " box tests in batches of " +
                 std::to_string(settings.box_batch) + ")" +
                 (m.occlusion_probe ? ": kept if the tests cull at least 5% of the nodes they test over the first " +
                                          std::to_string(kOcclusionProbeFrames) + " frames"
                                    : ": as asked") +
                 "\n";
  }
  m.choices += "normal-cone culling " + cone_why + "\n";
  m.choices += backFacesChoice(settings.back_faces) + "\n";
  m.choices += std::string("prefetching ") + (settings.prefetch ? "on (" : "off") +
               (settings.prefetch ? std::string(settings.predictor == selection::PredictorKind::kQuadratic
                                                    ? "quadratic" : "linear") +
                                        " prediction " + std::to_string(settings.prefetch_frames_ahead) +
                                        " frames ahead, " + mib(settings.prefetch_bytes_per_frame) + " per frame)"
                                  : "") +
               "; cache " + mib(settings.cache_bytes) + ", GPU arena " + mib(settings.gpu_bytes) + "\n";
  if (settings.prefetch) m.lookahead = std::thread([&m] { m.lookaheadLoop(); });
  return true;
}

const std::string& DatasetTile::choices() const { return impl_->choices; }
const dataset::Hierarchy& DatasetTile::hierarchy() const { return impl_->reader.hierarchy(); }
std::uint64_t DatasetTile::totalTriangles() const { return impl_->reader.hierarchy().total_triangles; }
unsigned DatasetTile::framebuffer() const { return impl_->renderer.target().framebuffer; }
void DatasetTile::finish() { impl_->renderer.finish(); }
BackFaceFrame DatasetTile::backFaces() const { return impl_->renderer.backFaces(); }
RgbImage DatasetTile::readback() { return impl_->renderer.readback(); }

void DatasetTile::draw(const selection::SelectionView& view, double time_s, double slack_ms,
                       proto::FrameStats& stats) {
  Impl& m = *impl_;
  FrameTally out;
  ++m.frame;
  m.fetcher->beginFrame();

  // Geometry that arrived, then the selection against what is drawable.
  const auto t_upload = Clock::now();
  m.takeArrivals();
  m.frame_upload_bytes = m.renderer.pumpUploads().bytes;
  double fetch_wait_ms = m.settings.max_fetch_wait_ms;
  // A cold start (nothing drawable yet) waits for its geometry rather than
  // showing an empty first frame.
  const bool cold = m.renderer.levelCount() == 0;
  if (cold) fetch_wait_ms = std::max(fetch_wait_ms, kColdStartWaitMs);
  out.upload_ms += msSince(t_upload);
  const auto start = Clock::now();
  const auto after = [&](double ms) {
    return start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(ms));
  };
  const Clock::time_point wait_limit = after(fetch_wait_ms), frame_end = after(slack_ms);
  // Stalled draws may wait at the end of the frame when it has time to wait
  // in, except in a cold start's first attempt: its box tests ran against
  // an empty depth buffer and found everything visible, so it is drawn again
  // whole once its levels came.
  const bool may_defer = fetch_wait_ms > 0.0 || slack_ms > 0.0;
  m.may_defer = may_defer && !cold;
  bool tested = false;
  std::size_t late = 0;
  for (;;) {
    const auto t_attempt = Clock::now();
    tested = m.drawOnce(view, out);
    late = m.drawDeferred(wait_limit, frame_end, out);
    // What is still missing (levels an ancestor stood in for) needs the
    // frame drawn again whole, since the box tests depend on everything
    // drawn before them: wait for it up to fetch_wait_ms, or while a redraw
    // as long as this attempt still ends within the slack of a frame-rate cap.
    Impl::Misses left = m.missesLeft();
    if (left.arrived == 0 && left.waitable == 0) break;
    const auto now = Clock::now();
    const auto until = std::max(wait_limit, frame_end - (now - t_attempt));
    if (now >= until) break;
    if (left.waitable > 0) {
      const auto time_left = std::chrono::duration_cast<std::chrono::milliseconds>(until - now);
      m.fetcher->waitIdle(std::max(time_left, std::chrono::milliseconds(1)));
      m.uploadFetched();
      // Also completes CPU-cache hits the attempt queued past its upload budget.
      m.frame_upload_bytes += m.renderer.pumpUploads(0).bytes;
      out.fetch_wait_ms += msSince(now);
      left = m.missesLeft();
    }
    if (left.arrived == 0) break;  // nothing more came in time
    m.may_defer = may_defer;
  }
  if (tested) {
    if (m.occlusion_probe) {
      const selection::SelectionStats& st = m.selector->stats();
      m.probe_tests += st.occlusion_tests;
      m.probe_culled += st.culled_occlusion;
      if (++m.probe_frames == kOcclusionProbeFrames) {
        m.occlusion_probe = false;
        const double share = m.probe_tests ? static_cast<double>(m.probe_culled) / m.probe_tests : 0.0;
        char line[256];
        const bool keep = share >= kOcclusionKeepShare;
        std::snprintf(line, sizeof line,
                      "occlusion tests %s: over %d frames they culled %llu of %llu tested nodes (%.1f%%)\n",
                      keep ? "kept" : "turned off", kOcclusionProbeFrames,
                      static_cast<unsigned long long>(m.probe_culled), static_cast<unsigned long long>(m.probe_tests),
                      100.0 * share);
        m.choices += line;
        std::fprintf(stderr, "%s%s", m.settings.log_prefix.c_str(), line);
        if (!keep) {
          m.selection.visibility = selection::VisibilityMode::kAll;
          m.selection.triangle_budget = m.settings.triangle_budget;
        }
      }
    }
  }

  out.draw_ms += m.renderer.drawBackPass().draw_ms;

  const selection::SelectionStats& st = m.selector->stats();
  if (m.selection.cone_marking && m.cone_frames < kOcclusionProbeFrames) {
    m.cone_triangles += st.triangles_marked_cone;
    m.cone_drawn_triangles += st.triangles_drawn;
    if (++m.cone_frames == kOcclusionProbeFrames) {
      char line[256];
      std::snprintf(line, sizeof line,
                    "normal-cone culling: over %d frames %llu of %llu selected triangles (%.1f%%) were in leaves "
                    "facing away, left out of the main pass\n",
                    kOcclusionProbeFrames, static_cast<unsigned long long>(m.cone_triangles),
                    static_cast<unsigned long long>(m.cone_drawn_triangles),
                    m.cone_drawn_triangles ? 100.0 * static_cast<double>(m.cone_triangles) /
                                                 static_cast<double>(m.cone_drawn_triangles)
                                           : 0.0);
      m.choices += line;
      std::fprintf(stderr, "%s%s", m.settings.log_prefix.c_str(), line);
    }
  }
  stats.triangles = out.triangles;
  stats.chunks_drawn = out.nodes_drawn;
  stats.chunks_total = static_cast<std::uint32_t>(m.reader.hierarchy().nodes.size());
  stats.cull_ms = static_cast<float>(out.visibility_ms);
  stats.draw_ms = static_cast<float>(out.draw_ms + out.upload_ms);
  stats.nodes_visible = static_cast<std::uint32_t>(st.nodes_visible);
  stats.nodes_drawn = out.nodes_drawn;
  stats.stalls = static_cast<std::uint32_t>(st.stalls - late);
  stats.late_draws = static_cast<std::uint32_t>(late);
  const ooc::OocStats os = m.fetcher->endFrame();
  stats.cache_hits = static_cast<std::uint32_t>(os.hits);
  stats.cache_misses = static_cast<std::uint32_t>(os.misses);
  stats.bytes_demand = os.demand_bytes_read;
  stats.bytes_prefetch = os.prefetch_bytes_read;
  stats.resident_bytes = m.cache->accountedBytes() + m.renderer.usedBytes();
  stats.visibility_ms = static_cast<float>(out.visibility_ms);
  stats.fetch_wait_ms = static_cast<float>(out.fetch_wait_ms + os.poll_wait_ms);

  // The camera, for the look-ahead thread (gpu_set follows the arena as
  // levels are queued and released).
  if (m.settings.prefetch) {
    {
      std::lock_guard<std::mutex> lock(m.lookahead_mutex);
      m.predictor.add({time_s, view.camera});
      m.last_view = view;
      m.lookahead_new = true;
    }
    m.lookahead_cv.notify_one();
  }
}

}  // namespace tessera

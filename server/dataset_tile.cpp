// The frame's drawing of an out-of-core tile (dataset_tile.h): the selection
// against what is drawable, the draws, cPLP's box tests of the rest of the
// front (iWalk, seeds/000 ch. 4.2 and 4.3.2), late draws and redraws while
// the frame has time to wait. Cost per frame: the selection (O(nodes
// visited)), one upload pass bounded by its byte budget, the draws, and for
// cPLP one batch of box tests per box_batch front nodes, two batches in
// flight so the CPU never waits on one result.
#include "server/dataset_tile.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <span>
#include <unordered_set>

#include "common/clock.h"
#include "dataset/dataset_reader.h"
#include "ooc/geometry_cache.h"
#include "ooc/geometry_fetcher.h"
#include "render/node_renderer.h"
#include "server/dataset_choices.h"
#include "server/gpu_residency.h"
#include "server/look_ahead.h"

namespace tessera {
namespace {

using Clock = std::chrono::steady_clock;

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
  DatasetChoices choices;
  std::unique_ptr<GpuResidency> residency;
  LookAhead lookahead;
  // Stall draws put off to the end of the frame: a visible node whose wanted
  // level is not resident, drawn after its level had the frame's remaining
  // time to arrive (drawDeferred), else at the coarser level it fell back to.
  bool may_defer = false;        // this attempt has time to wait in
  double attempt_draw_ms = 0.0;  // draw time of the attempt so far (drawOnce resets it)
  std::vector<selection::DrawItem> deferred;
  std::unordered_set<std::uint64_t> late_keys;  // wanted levels drawn late this attempt
  // The frame's FrameRest::moved: a newer camera ends the waits.
  std::function<bool()> moved;
  // At rest only the exact image's levels (leaves at level 0) count as
  // resident: a coarser stand-in drawn meanwhile would hold arena space the
  // exact levels need until the next frame. A level that does not come in
  // the wait is left out of that frame instead.
  bool exact_levels_only = false;
  RestProgress rest_progress;

  bool interrupted() const { return moved && moved(); }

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
};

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
      residency->uploadPinned(std::move(pin));
    } else {
      fetcher->request(lk, ooc::Priority::Demand);
    }
  }
}

void DatasetTile::Impl::runSelection(const selection::SelectionView& view) {
  selector->begin(view, selection, [this](std::uint32_t node, int level) {
    if (exact_levels_only && (level != 0 || reader.hierarchy().nodes[node].child_count != 0)) return false;
    return residency->makeResident({node, static_cast<std::uint32_t>(level)});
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
  const double draw_ms =
      out.triangles ? attempt_draw_ms * static_cast<double>(wanted_triangles) / static_cast<double>(out.triangles)
                    : 0.0;
  const Clock::time_point deadline =
      std::max(wait_limit, frame_end - std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double, std::milli>(2.0 * draw_ms)));
  std::unordered_set<std::uint64_t> failed;  // bad or refused this frame: drawn as they are
  // Wanted levels queued for upload in an earlier frame are this frame's
  // now, so that no upload during the wait releases them.
  for (const selection::DrawItem& d : deferred) {
    const NodeKey k = wantedKey(d);
    if (renderer.isPresent(k)) residency->keep(k);
  }
  for (;;) {
    residency->uploadAllQueued();
    std::size_t waitable = 0;
    for (const selection::DrawItem& d : deferred) {
      const NodeKey k = wantedKey(d);
      if (!renderer.isResident(k) && !failed.count(k.packed()) && residency->mayStillArrive(k)) ++waitable;
    }
    const auto now = Clock::now();
    if (waitable == 0 || now >= deadline || interrupted()) break;
    const std::size_t came =
        residency->uploadFetched(std::chrono::duration_cast<std::chrono::microseconds>(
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
      residency->keep(k);
      late_keys.insert(k.packed());
      d.node = d.wanted_node;
      d.level = d.wanted_level;
      ++avoided;
    } else if (d.level == d.wanted_level) {
      continue;  // undrawn: nothing stands in for it
    }            // else the fallback, which makeResident kept in the arena
    items.push_back(d);
  }
  drawItems(items, out);
  deferred.clear();
  return avoided;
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

DatasetTile::Impl::Misses DatasetTile::Impl::missesLeft() const {
  Misses m;
  for (const selection::FetchRequest& r : selector->fetchRequests()) {
    const NodeKey key{r.node, static_cast<std::uint32_t>(r.level)};
    if (late_keys.count(key.packed())) continue;
    if (renderer.isResident(key)) {
      ++m.arrived;
      continue;
    }
    if (residency->mayStillArrive(key)) ++m.waitable;
  }
  return m;
}

DatasetTile::DatasetTile() : impl_(std::make_unique<Impl>()) {}

DatasetTile::~DatasetTile() {
  Impl& m = *impl_;
  m.lookahead.stop();
  if (m.residency) m.residency->dropWaiting();
  if (m.fetcher) m.fetcher->stop();
  m.renderer.releaseAll();  // drops the pins of levels still uploading
  m.residency.reset();
  m.fetcher.reset();
  m.cache.reset();
}

void RestProgress::frameDrawn(bool rest, bool exact, std::uint64_t stalls) {
  exact_ = exact;
  if (!rest) {
    fewest_stalls_ = ~0ull;
    frames_without_progress_ = 0;
  } else if (stalls < fewest_stalls_) {
    fewest_stalls_ = stalls;
    frames_without_progress_ = 0;
  } else {
    ++frames_without_progress_;
  }
}

bool DatasetTile::settled() const { return impl_->rest_progress.settled(); }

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

  m.residency = std::make_unique<GpuResidency>(m.renderer, h, *m.cache, *m.fetcher, settings.gpu_bytes,
                                               settings.upload_bytes_per_frame);
  m.selection = m.choices.decide(settings, h);
  if (settings.prefetch) {
    m.lookahead.start(h, m.selection, settings.predictor, settings.prefetch_frames_ahead, *m.fetcher,
                      [&m](std::uint32_t node, int level) {
                        const ooc::LevelKey key{node, static_cast<std::uint32_t>(level)};
                        return m.cache->isResident(key) || m.residency->inArena(key);
                      });
  }
  return true;
}

const std::string& DatasetTile::choices() const { return impl_->choices.text(); }
const dataset::Hierarchy& DatasetTile::hierarchy() const { return impl_->reader.hierarchy(); }
std::uint64_t DatasetTile::totalTriangles() const { return impl_->reader.hierarchy().total_triangles; }
unsigned DatasetTile::framebuffer() const { return impl_->renderer.target().framebuffer; }
void DatasetTile::finish() { impl_->renderer.finish(); }
BackFaceFrame DatasetTile::backFaces() const { return impl_->renderer.backFaces(); }
RgbImage DatasetTile::readback() { return impl_->renderer.readback(); }

void DatasetTile::draw(const selection::SelectionView& view, double time_s, double slack_ms, const FrameRest& rest,
                       double error_px, proto::FrameStats& stats) {
  Impl& m = *impl_;
  FrameTally out;
  m.fetcher->beginFrame();
  m.moved = rest.moved;
  // At rest the frame draws the exact image's settings; the moving ones
  // (which the automatic choices keep measuring) come back after it.
  FrameSelection frame_selection(m.selection, rest, error_px, selection::VisibilityMode::kConservative,
                                 m.settings.cplp_seed_triangles);
  m.exact_levels_only = rest.rest;
  m.residency->liftUploadBudget(rest.rest);

  // Geometry that arrived, then the selection against what is drawable.
  const auto t_upload = Clock::now();
  m.residency->beginFrame();
  double fetch_wait_ms = m.settings.max_fetch_wait_ms;
  // A cold start (nothing drawable yet) waits for its geometry rather than
  // showing an empty first frame.
  const bool cold = m.renderer.levelCount() == 0;
  if (cold) fetch_wait_ms = std::max(fetch_wait_ms, kDatasetColdStartWaitMs);
  fetch_wait_ms = frame_selection.waitMs(fetch_wait_ms);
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
    if (now >= until || m.interrupted()) break;
    if (left.waitable > 0) {
      // In slices, so that a newer camera ends the wait.
      for (bool idle = false; !idle && !m.interrupted();) {
        const auto time_left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
        if (time_left.count() <= 0) break;
        idle = m.fetcher->waitIdle(std::min(time_left, std::chrono::milliseconds(20)));
      }
      m.residency->uploadFetched();
      // Also completes CPU-cache hits the attempt queued past its upload budget.
      m.residency->uploadAllQueued();
      out.fetch_wait_ms += msSince(now);
      left = m.missesLeft();
    }
    if (left.arrived == 0) break;  // nothing more came in time
    m.may_defer = may_defer;
  }
  out.draw_ms += m.renderer.drawBackPass().draw_ms;

  const selection::SelectionStats& st = m.selector->stats();
  stats.triangles = out.triangles;
  stats.chunks_drawn = out.nodes_drawn;
  stats.chunks_total = static_cast<std::uint32_t>(m.reader.hierarchy().nodes.size());
  stats.cull_ms = static_cast<float>(out.visibility_ms);
  stats.draw_ms = static_cast<float>(out.draw_ms + out.upload_ms);
  stats.nodes_visible = static_cast<std::uint32_t>(st.nodes_visible);
  stats.nodes_drawn = out.nodes_drawn;
  stats.stalls = static_cast<std::uint32_t>(st.stalls - late);
  stats.late_draws = static_cast<std::uint32_t>(late);
  frame_selection.end(stats.stalls, m.rest_progress, stats);
  if (!rest.rest) m.choices.afterFrame(tested, st, m.selection);
  m.moved = nullptr;
  const ooc::OocStats os = m.fetcher->endFrame();
  stats.cache_hits = static_cast<std::uint32_t>(os.hits);
  stats.cache_misses = static_cast<std::uint32_t>(os.misses);
  stats.bytes_demand = os.demand_bytes_read;
  stats.bytes_prefetch = os.prefetch_bytes_read;
  stats.resident_bytes = m.cache->accountedBytes() + m.renderer.usedBytes();
  stats.visibility_ms = static_cast<float>(out.visibility_ms);
  stats.fetch_wait_ms = static_cast<float>(out.fetch_wait_ms + os.poll_wait_ms);

  // The camera, for the look-ahead thread (GpuResidency::inArena follows the
  // arena as levels are queued and released).
  m.lookahead.post(time_s, view);
}

}  // namespace tessera

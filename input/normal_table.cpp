// The normal pass of streamed inputs without normals: one read of the file
// (per window of vertices for OBJ and PLY) feeding the crease-angle rule of
// common/crease_normals.h. Cost: a second parse of the file, plus 48 bytes of
// groups per vertex (OBJ, PLY) or about 112 bytes per distinct position (STL).
#include "input/normal_table.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "input/stl_parser.h"

namespace tessera {

namespace {

constexpr std::size_t kChunkTriangles = 8192;

bool finite(const glm::dvec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

}  // namespace

IndexedNormalTable::IndexedNormalTable(const std::function<std::unique_ptr<IndexedParser>()>& open,
                                       const CreaseNormalRule& rule, const VertexStoreOptions& options,
                                       const ProgressBytes& progress) {
  budget_.bytes_left = options.memory_bytes / 2;
  store_ = std::make_unique<RecordStore>(sizeof(NormalSlots), options, &budget_, "vertex normal groups");
  const std::uint64_t window =
      std::max<std::uint64_t>(options.memory_bytes / 2 / sizeof(NormalSlots), std::uint64_t{1} << 16);
  std::vector<NormalSlots> groups;
  NormalSlots outside;  // corners of other windows add here, unread
  std::uint64_t lo = 0;
  for (;;) {
    ++passes_;
    std::unique_ptr<IndexedParser> parser = open();
    MeshAssembly& m = parser->assembly();
    VertexStore& vertices = parser->vertices();
    const std::uint64_t hi = lo + window;
    groups.assign(0, NormalSlots{});
    StoredVertex v[3];
    bool more = true;
    while (more) {
      more = parser->parseMore(kChunkTriangles);
      groups.resize(static_cast<std::size_t>(std::clamp(vertices.size(), lo, hi) - lo));
      const std::uint64_t n = vertices.size();
      for (std::size_t k = 0; k + 2 < m.corners.size(); k += 3) {
        const std::uint32_t i[3] = {m.corners[k], m.corners[k + 1], m.corners[k + 2]};
        if (i[0] >= n || i[1] >= n || i[2] >= n) continue;
        if (i[0] == i[1] || i[1] == i[2] || i[0] == i[2]) continue;
        const bool mine[3] = {i[0] >= lo && i[0] < hi, i[1] >= lo && i[1] < hi, i[2] >= lo && i[2] < hi};
        if (!(mine[0] || mine[1] || mine[2])) continue;
        for (int c = 0; c < 3; ++c) vertices.get(i[c], v[c]);
        if (!(finite(v[0].position) && finite(v[1].position) && finite(v[2].position))) continue;
        NormalSlots* s[3];
        for (int c = 0; c < 3; ++c) s[c] = mine[c] ? &groups[i[c] - lo] : &outside;
        rule.addFace(v[0].position, v[1].position, v[2].position, *s[0], *s[1], *s[2]);
      }
      parser->clearPending();
      if (progress) progress(parser->offset(), parser->size());
    }
    for (const NormalSlots& g : groups) store_->append(&g);
    if (vertices.size() <= hi) break;
    lo = hi;
  }
}

void IndexedNormalTable::get(std::uint64_t index, NormalSlots& out) {
  if (index >= store_->size()) {
    out = NormalSlots{};
    return;
  }
  store_->get(index, &out);
}

std::size_t StlNormalTable::Hash::operator()(const glm::dvec3& p) const {
  std::uint64_t h = 0x9e3779b97f4a7c15ull;
  for (int a = 0; a < 3; ++a) {
    const double v = p[a] == 0.0 ? 0.0 : p[a];  // -0 and +0 weld, as in readStl
    h = (h ^ std::bit_cast<std::uint64_t>(v)) * 0xff51afd7ed558ccdull;
    h ^= h >> 32;
  }
  return static_cast<std::size_t>(h);
}

StlNormalTable::StlNormalTable(const std::string& path, const CreaseNormalRule& rule, std::uint64_t memory_bytes,
                               const ProgressBytes& progress) {
  // A map node of libstdc++: the key, the groups, the cached hash and the
  // next pointer, about 96 bytes, plus a bucket pointer.
  constexpr std::uint64_t kEntryBytes = sizeof(glm::dvec3) + sizeof(NormalSlots) + 2 * sizeof(void*) + 16;
  const std::uint64_t max_entries = memory_bytes / kEntryBytes;
  StlParser parser(path);
  ReadReport scratch;
  std::vector<StlFacet> facets;
  while (true) {
    facets.clear();
    if (parser.read(facets, kChunkTriangles, scratch) == 0) break;
    for (const StlFacet& f : facets) {
      const glm::dvec3& a = f.corners[0];
      const glm::dvec3& b = f.corners[1];
      const glm::dvec3& c = f.corners[2];
      if (!(finite(a) && finite(b) && finite(c)) || a == b || b == c || a == c) continue;
      NormalSlots& sa = groups_[a];
      NormalSlots& sb = groups_[b];
      NormalSlots& sc = groups_[c];
      rule.addFace(a, b, c, sa, sb, sc);
    }
    if (progress) progress(parser.offset(), parser.size());
    if (groups_.size() > max_entries) {
      complete_ = false;
      note_ = path + ": more distinct vertices than fit in " + std::to_string(memory_bytes >> 20) +
              " MiB for welding (over " + std::to_string(max_entries) +
              "): facet normals kept (flat shading); give more --memory for smooth normals";
      groups_.clear();
      return;
    }
  }
}

const NormalSlots& StlNormalTable::at(const glm::dvec3& position) const {
  const auto it = groups_.find(position);
  return it == groups_.end() ? none_ : it->second;
}

}  // namespace tessera

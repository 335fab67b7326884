// The built-in plant as a TriangleSource: PlantStream's units turned into
// triangle soup. O(triangles) time after the generator's counting passes;
// memory: one unit.
#include <algorithm>
#include <cassert>

#include "input/plant_stream.h"
#include "input/sources.h"

namespace tessera {

namespace {

class PlantSource final : public TriangleSource {
 public:
  explicit PlantSource(const PlantOptions& options) : stream_(options), seed_(options.seed) {}

  bool next(TriangleBatch& out, std::size_t max_triangles) override {
    assert(max_triangles > 0);
    out.clear();
    while (out.triangleCount() < max_triangles) {
      if (pos_ == unit_.triangleCount()) {
        pos_ = 0;
        if (!stream_.nextUnit(unit_)) {
          unit_ = Mesh{};
          break;
        }
        continue;
      }
      const std::size_t end = std::min(unit_.triangleCount(), pos_ + (max_triangles - out.triangleCount()));
      for (std::size_t k = 3 * pos_; k < 3 * end; ++k) {
        const std::uint32_t v = unit_.indices[k];
        out.corners.push_back(unit_.positions[v]);
        out.normals.push_back(unit_.normals[v]);
        out.colors.push_back(unit_.colors[v]);
      }
      report_.triangles += end - pos_;
      pos_ = end;
    }
    return out.triangleCount() > 0;
  }
  bool hasNormals() const override { return true; }
  bool hasColors() const override { return true; }
  std::uint64_t progressDone() const override { return report_.triangles; }
  std::uint64_t progressTotal() const override { return stream_.totalTriangles(); }
  const ReadReport& report() const override { return report_; }
  std::string description() const override {
    return "plant seed " + std::to_string(seed_) + " (" + std::to_string(stream_.totalTriangles()) + " triangles)";
  }

 private:
  PlantStream stream_;
  std::uint64_t seed_;
  Mesh unit_;
  std::size_t pos_ = 0;
  ReadReport report_;
};

}  // namespace

std::unique_ptr<TriangleSource> plantSource(const PlantOptions& options) {
  return std::make_unique<PlantSource>(options);
}

}  // namespace tessera

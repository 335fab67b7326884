// tessera-bench-coefficients: what the builder's coverage proxy costs and how
// far its visibility coefficients are from drawing every triangle, on the
// leaves of a built dataset. For each leaf (all, or --leaves of them spread
// evenly) the reference is the finest level drawn whole; each variant draws
// a proxy: the coarsest level of the leaf's chain whose stored error is at
// most L pixels of the 64x64 view (L = 0: the finest), clustered on a grid
// of C pixels (C = 0: not clustered); tessera-build's proxy is 1:1. Prints
// per variant the triangles drawn against the reference, the CPU seconds of
// making the proxy and of drawing it (the process's, llvmpipe's threads
// included; tessera-build draws with LP_NUM_THREADS=0, so run this with it
// to time as the builder draws), and the coefficients' error in 255ths.
// The variant "leaf" is tessera-build's choice (leafCoverageProxy).
// Figures, never assertions.
//   tessera-bench-coefficients DATASET [--leaves N] [--variant L:C|leaf ...]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include <malloc.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include "builder/visibility_coefficients.h"
#include "dataset/dataset_reader.h"

namespace tessera {
namespace {

double cpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Variant {
  bool leaf = false;            // leafCoverageProxy, not L:C
  double level_pixels = 0.0;    // L
  double cluster_pixels = 0.0;  // C
  std::uint64_t triangles = 0;
  double proxy_s = 0.0, draw_s = 0.0;
  std::vector<int> errors;  // |coefficient - reference| per leaf and direction
};

bool parseVariant(const std::string& text, Variant& v) {
  if (text == "leaf") {
    v.leaf = true;
    return true;
  }
  const auto colon = text.find(':');
  if (colon == std::string::npos) return false;
  try {
    v.level_pixels = std::stod(text.substr(0, colon));
    v.cluster_pixels = std::stod(text.substr(colon + 1));
  } catch (const std::exception&) {
    return false;
  }
  return v.level_pixels >= 0.0 && v.cluster_pixels >= 0.0;
}

Mesh toMesh(const dataset::NodeGeometry& g, const glm::dvec3& origin) {
  Mesh m;
  m.positions.reserve(g.positions.size());
  for (const glm::vec3& p : g.positions) m.positions.push_back(origin + glm::dvec3(p));
  m.indices = g.indices;
  return m;
}

int run(int argc, char** argv) {
  CLI::App app{"Cost and accuracy of the builder's coverage proxy against drawing every triangle of each leaf"};
  std::string dir;
  std::size_t max_leaves = 0;
  std::vector<std::string> variant_texts{"0:0", "0:1", "0.5:1", "1:1", "2:2", "leaf"};
  app.add_option("dataset", dir, "dataset directory (tessera-build output)")->required();
  app.add_option("--leaves", max_leaves, "leaves to measure, spread evenly (0: all)");
  app.add_option("--variant", variant_texts,
                 "L:C, the proxy from the coarsest level within L pixels, clustered at C pixels (0: not); "
                 "leaf: tessera-build's choice per leaf");
  CLI11_PARSE(app, argc, argv);

  // The heap as tessera-build sets it at --memory 1G: freed blocks stay
  // mapped, so llvmpipe's per-draw buffers do not fault their pages in again.
  ::mallopt(M_MMAP_THRESHOLD, 64 << 20);
  ::mallopt(M_TRIM_THRESHOLD, 256 << 20);
  std::vector<Variant> variants;
  for (const std::string& t : variant_texts) {
    Variant v;
    if (!parseVariant(t, v)) {
      std::fprintf(stderr, "tessera-bench-coefficients: --variant %s: expected L:C (two numbers >= 0) or leaf\n",
                   t.c_str());
      return 2;
    }
    variants.push_back(v);
  }
  dataset::DatasetReader reader;
  std::string error;
  if (!reader.open(dir, error)) {
    std::fprintf(stderr, "tessera-bench-coefficients: %s\n", error.c_str());
    return 1;
  }
  const dataset::Hierarchy& h = reader.hierarchy();
  std::vector<std::uint32_t> leaves;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    if (h.nodes[n].child_count == 0 && h.nodes[n].level_count > 0) leaves.push_back(n);
  }
  if (max_leaves > 0 && leaves.size() > max_leaves) {
    std::vector<std::uint32_t> picked;
    for (std::size_t i = 0; i < max_leaves; ++i) picked.push_back(leaves[i * leaves.size() / max_leaves]);
    leaves = std::move(picked);
  }
  builder::VisibilityRenderer renderer;
  if (!leaves.empty()) {
    // Untimed: the GL context and the shaders' first compile would count in
    // the first leaf's reference otherwise.
    dataset::NodeGeometry g;
    builder::VisibilityCoefficients unused{};
    if (reader.loadLevel(leaves[0], 0, g, error)) {
      renderer.compute(toMesh(g, h.nodes[leaves[0]].origin), h.nodes[leaves[0]].box, unused);
    }
  }
  std::uint64_t reference_triangles = 0;
  double reference_s = 0.0;
  for (std::size_t i = 0; i < leaves.size(); ++i) {
    const dataset::NodeRecord& node = h.nodes[leaves[i]];
    std::vector<Mesh> levels;
    std::vector<const Mesh*> level_pointers;
    std::vector<float> errors_m;
    for (std::uint32_t l = 0; l < node.level_count; ++l) {
      dataset::NodeGeometry g;
      if (!reader.loadLevel(leaves[i], l, g, error)) {
        std::fprintf(stderr, "tessera-bench-coefficients: %s\n", error.c_str());
        return 1;
      }
      levels.push_back(toMesh(g, node.origin));
      errors_m.push_back(node.levels[l].error_m);
    }
    for (const Mesh& m : levels) level_pointers.push_back(&m);
    builder::VisibilityCoefficients reference{};
    double t0 = cpuSeconds();
    if (!renderer.compute(levels[0], node.box, reference)) {
      std::fprintf(stderr, "tessera-bench-coefficients: %s\n", renderer.unavailableReason().c_str());
      return 1;
    }
    reference_s += cpuSeconds() - t0;
    reference_triangles += levels[0].triangleCount();
    for (Variant& v : variants) {
      t0 = cpuSeconds();
      const Mesh& source = levels[builder::coverageProxyLevel(errors_m, node.box, v.level_pixels)];
      const Mesh proxy = v.leaf                   ? builder::leafCoverageProxy(level_pointers, errors_m, node.box)
                         : v.cluster_pixels > 0.0 ? builder::coverageProxy(source, node.box, v.cluster_pixels)
                                                  : source;
      const double t1 = cpuSeconds();
      builder::VisibilityCoefficients got{};
      renderer.compute(proxy, node.box, got);
      v.draw_s += cpuSeconds() - t1;
      v.proxy_s += t1 - t0;
      v.triangles += proxy.triangleCount();
      for (std::size_t k = 0; k < got.size(); ++k) v.errors.push_back(std::abs(int(got[k]) - int(reference[k])));
    }
    if (isatty(fileno(stderr)) && (i + 1) % 16 == 0) std::fprintf(stderr, "\r%zu/%zu leaves", i + 1, leaves.size());
  }
  if (isatty(fileno(stderr))) std::fprintf(stderr, "\r");
  std::printf("%s: %zu leaves, %llu triangles in their finest levels, drawn whole in %.2f s CPU\n", dir.c_str(),
              leaves.size(), static_cast<unsigned long long>(reference_triangles), reference_s);
  std::printf("%-8s %12s %8s %9s %9s %9s %8s %8s %8s\n", "L:C", "triangles", "share", "proxy_s", "draw_s", "speedup",
              "mean", "p99", "max");
  for (Variant& v : variants) {
    std::sort(v.errors.begin(), v.errors.end());
    double sum = 0.0;
    for (int e : v.errors) sum += e;
    const double mean = v.errors.empty() ? 0.0 : sum / static_cast<double>(v.errors.size());
    const int p99 = v.errors.empty() ? 0 : v.errors[v.errors.size() * 99 / 100];
    const int worst = v.errors.empty() ? 0 : v.errors.back();
    char name[32];
    std::snprintf(name, sizeof name, "%g:%g", v.level_pixels, v.cluster_pixels);
    if (v.leaf) std::snprintf(name, sizeof name, "leaf");
    std::printf("%-8s %12llu %8.3f %9.2f %9.2f %9.2f %8.2f %8d %8d\n", name,
                static_cast<unsigned long long>(v.triangles),
                reference_triangles ? static_cast<double>(v.triangles) / static_cast<double>(reference_triangles) : 0.0,
                v.proxy_s, v.draw_s, (v.proxy_s + v.draw_s) > 0 ? reference_s / (v.proxy_s + v.draw_s) : 0.0, mean, p99,
                worst);
  }
  std::printf(
      "errors in 255ths of a coefficient against the finest level drawn whole; speedup = its draw time over"
      " the variant's proxy + draw time\n");
  return 0;
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv) { return tessera::run(argc, argv); }

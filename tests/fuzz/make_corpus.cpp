// Writes the seed corpus of every fuzz target (tests/fuzz/corpus/<target>/)
// from the project's own encoders and small hand-written files, so the seeds
// stay valid when a format changes: rerun with the corpus directory as the
// only argument. Deterministic; each file is a few KB at most.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "common/protocol.h"
#include "dataset/dataset_writer.h"
#include "dataset/octree_cells.h"
#include "dataset/point_payload.h"
#include "tests/dataset/dataset_test_util.h"
#include "tests/fuzz/fuzz_util.h"
#include "tests/fuzz/hdf5_plan_fuzz.h"

namespace {

namespace fs = std::filesystem;
using namespace tessera;
using Bytes = std::vector<std::uint8_t>;

fs::path g_root;

void put(const std::string& target, const std::string& name, const void* data, std::size_t size) {
  fs::create_directories(g_root / target);
  fuzz::writeFile((g_root / target / name).string(), data, size);
  std::printf("%s/%s: %zu bytes\n", target.c_str(), name.c_str(), size);
}
void put(const std::string& target, const std::string& name, const Bytes& b) { put(target, name, b.data(), b.size()); }
void put(const std::string& target, const std::string& name, const std::string& s) {
  put(target, name, s.data(), s.size());
}

Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

template <typename T>
void append(Bytes& b, T v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  b.insert(b.end(), p, p + sizeof v);
}

void protocolSeeds() {
  using namespace tessera::proto;
  const Bytes hello = encode(Hello{1, 4, 640, 480, 160, 120});
  FrameStats s;
  s.tile = 2, s.frame = 7, s.seq = 9, s.triangles = 123456, s.chunks_drawn = 3, s.chunks_total = 8;
  s.draw_ms = 4.5f, s.frame_ms = 16.6f, s.nodes_visible = 12, s.bytes_demand = 65536;
  const Bytes stats = encode(s);
  Thumbnail t;
  t.tile = 0, t.frame = 3, t.seq = 4, t.width = 2, t.height = 2;
  t.rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
  const Bytes thumb = encode(t);
  const Bytes welcome = encode(Welcome{5, 4});
  CameraMsg c;
  c.seq = 17, c.flags = kCameraCapture;
  c.camera = lookAt({1, 2, 3}, {0, 0, 0}, {0, 0, 1}, 0.9);
  const Bytes camera = encode(c);
  const Bytes control = encode(Control{ControlCommand::kQuit, 0});
  SceneBounds b;
  b.tile = 0, b.triangles = 69451;
  b.min = {-0.0946899, 0.0329874, -0.0618736}, b.max = {0.0610091, 0.187321, 0.0587997};
  const Bytes bounds = encode(b);
  put("protocol", "hello", hello);
  put("protocol", "frame_stats", stats);
  put("protocol", "thumbnail", thumb);
  put("protocol", "welcome", welcome);
  put("protocol", "camera", camera);
  put("protocol", "control", control);
  put("protocol", "scene_bounds", bounds);
  put("protocol", "scene_bounds_empty", encode(SceneBounds{}));
  put("protocol", "server_stream", cat({hello, bounds, stats, thumb, stats}));
  put("protocol", "client_stream", cat({welcome, camera, camera, control}));
  Bytes truncated = cat({welcome, camera});
  truncated.resize(truncated.size() - 5);
  put("protocol", "truncated_stream", truncated);
}

void meshSeeds() {
  put("ply", "ascii_normals_colors.ply",
      "ply\nformat ascii 1.0\ncomment a tetrahedron and a quad\nelement vertex 5\n"
      "property float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
      "element face 3\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0 0 0 -1 255 0 0 255\n1 0 0 1 0 0 0 255 0 255\n0 1 0 0 1 0 0 0 255 255\n"
      "0 0 1 0 0 1 9 9 9 255\n1 1 1 0.6 0.6 0.6 1 2 3 4\n"
      "3 0 2 1\n3 0 1 3\n4 1 2 4 3\n");
  {
    std::string s =
        "ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
        "property float x\nproperty float y\nproperty float z\nproperty float confidence\n"
        "element face 2\nproperty list uchar uint vertex_indices\nend_header\n";
    Bytes b(s.begin(), s.end());
    const float v[4][4] = {{0, 0, 0, 1}, {1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}};
    for (const auto& row : v) {
      for (float f : row) append(b, f);
    }
    const std::uint32_t faces[2][3] = {{0, 2, 1}, {0, 1, 3}};
    for (const auto& f : faces) {
      append(b, std::uint8_t{3});
      for (std::uint32_t i : f) append(b, i);
    }
    put("ply", "binary_le.ply", b);
  }
  {
    std::string s =
        "ply\nformat binary_big_endian 1.0\nelement vertex 4\n"
        "property double x\nproperty double y\nproperty double z\n"
        "element tristrips 1\nproperty list int int vertex_indices\n"
        "element camera 1\nproperty float view_px\nend_header\n";
    Bytes b(s.begin(), s.end());
    auto be = [&b](auto v) {
      const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
      for (std::size_t k = sizeof v; k-- > 0;) b.push_back(p[k]);
    };
    const double v[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.5}};
    for (const auto& row : v) {
      for (double d : row) be(d);
    }
    be(std::int32_t{5});
    for (std::int32_t i : {0, 1, 2, 3, -1}) be(i);
    be(1.5f);
    put("ply", "binary_be_tristrips.ply", b);
  }
  put("obj", "tetra.obj",
      "# a tetrahedron with normals, texture coordinates and a quad\n"
      "mtllib none.mtl\no tetra\ng side\n"
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1 0.5 0.5 0.5\n"
      "vt 0 0\nvt 1 0\nvt 0 1\n"
      "vn 0 0 -1\nvn 0 -1 0\nvn -1 0 0\nvn 0.57 0.57 0.57\n"
      "usemtl grey\ns 1\n"
      "f 1/1/1 3/3/1 2/2/1\nf 1//2 2//2 4//2\nf -5/-3/-2 -1/-2/-1 -2/-1/-1\n"
      "f 2 3 5 4\nl 1 2\n");
  put("obj", "colors_no_normals.obj",
      "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 1 1 0 1 1 1\nf 1 2 3\nf 2 4 3\nf 1 1 2\nf 1 2 9\n");
  put("stl", "ascii.stl",
      "solid tetra\n"
      "facet normal 0 0 -1\n outer loop\n  vertex 0 0 0\n  vertex 0 1 0\n  vertex 1 0 0\n endloop\nendfacet\n"
      "facet normal 0 -1 0\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 0 1\n endloop\nendfacet\n"
      "facet normal 0 0 0\n outer loop\n  vertex 1 0 0\n  vertex 0 1 0\n  vertex 0 0 1\n  vertex 1 1 1\n endloop\n"
      "endfacet\nendsolid tetra\n");
  {
    Bytes b(80, 0);
    const char header[] = "binary tetrahedron";
    std::memcpy(b.data(), header, sizeof header - 1);
    append(b, std::uint32_t{4});
    const float facets[4][12] = {{0, 0, -1, 0, 0, 0, 0, 1, 0, 1, 0, 0},
                                 {0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1},
                                 {-1, 0, 0, 0, 0, 0, 0, 0, 1, 0, 1, 0},
                                 {0.57735f, 0.57735f, 0.57735f, 1, 0, 0, 0, 1, 0, 0, 0, 1}};
    for (const auto& f : facets) {
      for (float x : f) append(b, x);
      append(b, std::uint16_t{0});
    }
    put("stl", "binary.stl", b);
  }
}

void textSeeds(const fs::path& source_dir) {
  for (const auto& e : fs::directory_iterator(source_dir / "config")) {
    if (e.is_regular_file() && e.path().extension() == ".json") {
      put("wall_config", e.path().filename().string(), dataset::test::readFile(e.path().string()));
    }
  }
  for (const auto& e : fs::directory_iterator(source_dir / "config" / "paths")) {
    if (e.is_regular_file())
      put("camera_path", e.path().filename().string(), dataset::test::readFile(e.path().string()));
  }
  put("camera_path", "extreme_times.path", "-1e308  0 0 5  1 0 5  0 0 1  50\n1e308  0 0 5  1 0 5  0 0 1  50\n");
  put("camera_path", "one_key.path", "0 0 0 5  0 0 0  0 1 0  60\n");
  put("camera_path", "spline.path",
      "# time eye target up fov\n0 -10 0 2  0 0 0  0 0 1  40\n1.5 0 -10 2 0 0 0 0 0 1 45 # comment\n"
      "3 10 0 2  0 0 0  0 0 2  50\n\t4.25e0 1e1 1e1 3  0 0 0  0 0.1 1  90\n");
}

void datasetSeeds() {
  using namespace tessera::dataset;
  dataset::test::ScratchDir scratch;
  std::string error;
  int k = 0;
  for (const bool colors : {false, true}) {
    WriterOptions options;
    options.has_colors = colors;
    options.normal_bits = colors ? 16 : 8;
    options.compress = !colors;
    const std::string dir = scratch / ("d" + std::to_string(k++));
    if (!test::writeSmallDataset(dir, options, error)) {
      std::fprintf(stderr, "make_corpus: %s\n", error.c_str());
      std::exit(1);
    }
    const Bytes hierarchy = test::readFile(dir + "/hierarchy.tsh");
    const Bytes pack = test::readFile(dir + "/" + packFileName(0));
    const std::string suffix = colors ? "_colors_n16_raw" : "_n8_zstd";
    put("hierarchy", "small" + suffix + ".tsh", hierarchy);
    Bytes reader;
    append(reader, static_cast<std::uint32_t>(hierarchy.size()));
    put("dataset_reader", "small" + suffix, cat({reader, hierarchy, pack}));
    // Every level's payload, with its expectation as the prefix.
    Hierarchy h;
    if (!decodeHierarchy(hierarchy.data(), hierarchy.size(), "h", h, error)) std::exit(1);
    for (std::size_t i = 0; i < h.nodes.size(); ++i) {
      if (h.nodes[i].level_count > 0) {  // the finest level of each node
        const LevelRecord& r = h.nodes[i].levels[0];
        Bytes prefix;
        append(prefix, r.vertex_count);
        append(prefix, r.triangle_count);
        prefix.push_back(static_cast<std::uint8_t>((h.hasNormals() ? 1 : 0) | (h.hasColors() ? 2 : 0)));
        prefix.insert(prefix.end(), 3, 0);
        // Positions are quantized to the node box, so any box decodes them.
        const Bytes payload(pack.begin() + static_cast<std::ptrdiff_t>(r.offset),
                            pack.begin() + static_cast<std::ptrdiff_t>(r.offset + r.length));
        put("payload", "node" + std::to_string(i) + suffix, cat({prefix, payload}));
      }
    }
  }
  // A payload without normals, far from the origin (box 2).
  {
    const Box3 box{{6.4e6, -3.2e6, 1.0e7}, {6.4e6 + 40, -3.2e6 + 25, 1.0e7 + 0.5}};
    Mesh m = test::boxMesh(Box3{{6.4e6 + 1, -3.2e6 + 1, 1.0e7 + 0.1}, {6.4e6 + 30, -3.2e6 + 20, 1.0e7 + 0.4}});
    PayloadOptions options;
    options.keep_normals = false;
    EncodedPayload enc;
    if (!encodePayload(MeshView::of(m), box, options, enc, error)) std::exit(1);
    Bytes prefix;
    append(prefix, enc.vertex_count);
    append(prefix, enc.triangle_count);
    prefix.insert(prefix.end(), {0, 2, 0, 0});
    put("payload", "far_no_normals", cat({prefix, enc.bytes}));
  }
  // cells.tsc for a root with two children (N = 3, F = 2) and for a root
  // with eight (N = 9, F = 8).
  {
    OctreeCells c;
    c.parameters.max_triangles_per_leaf = 1000;
    c.parameters.max_cell_depth = 20;
    c.cells = {{{0, 0, 0}, 8.0, 0}, {{0, 0, 0}, 4.0, 1}, {{4, 4, 4}, 2.0, 2}};
    put("cells", "three", cat({Bytes{2, 1}, encodeOctreeCells(c)}));
    c.cells.clear();
    c.parameters.lod_meshopt = false;
    c.parameters.lod_cluster = true;
    c.parameters.normal_bits = 16;
    c.cells.push_back({{-8, -8, -8}, 16.0, 0});
    for (int o = 0; o < 8; ++o) {
      c.cells.push_back({{o & 1 ? 0.0 : -8.0, o & 2 ? 0.0 : -8.0, o & 4 ? 0.0 : -8.0}, 8.0, 1});
    }
    put("cells", "nine", cat({Bytes{8, 7}, encodeOctreeCells(c)}));
  }
}

// Point payloads with their expectation as the prefix (fuzz_point_payload.cpp):
// every attribute combination the builder writes, raw and zstd, near and far
// from the origin, one to a few hundred points.
void pointSeeds() {
  using namespace tessera::dataset;
  struct Seed {
    const char* name;
    std::uint8_t box_index;
    Box3 box;
    std::size_t count;
    PointPayloadOptions options;
  };
  const Box3 far{{6.4e6, -3.2e6, 1.0e7}, {6.4e6 + 40, -3.2e6 + 25, 1.0e7 + 0.5}};
  const Seed seeds[] = {
      {"unit_plain_zstd", 0, {{0, 0, 0}, {1, 1, 1}}, 200, {false, false, false, true, 3}},
      {"box1_all_raw", 1, {{-2.5, 10, -7}, {4, 12.5, 3}}, 100, {true, true, true, false, 3}},
      {"far_scalars_zstd", 2, far, 64, {false, false, true, true, 3}},
      {"flat_one_point", 3, {{-1, -1, 0}, {1, 1, 0}}, 1, {true, false, false, true, 3}},
  };
  std::uint32_t state = 12345;  // a fixed LCG: the same seeds on every run
  const auto uniform = [&state] {
    state = state * 1664525u + 1013904223u;
    return (state >> 8) / 16777216.0;
  };
  for (const Seed& seed : seeds) {
    std::vector<glm::dvec3> positions(seed.count);
    std::vector<float> radii(seed.count), weights(seed.count), scalars(seed.count);
    std::vector<glm::vec3> normals(seed.count);
    std::vector<Rgba8> colors(seed.count);
    for (std::size_t i = 0; i < seed.count; ++i) {
      for (int a = 0; a < 3; ++a) positions[i][a] = seed.box.min[a] + uniform() * (seed.box.max[a] - seed.box.min[a]);
      radii[i] = static_cast<float>(0.01 * uniform() * pointRadiusScale(seed.box) * 256.0);
      weights[i] = static_cast<float>(uniform() * 4.0);
      scalars[i] = static_cast<float>(uniform() * 1000.0 - 500.0);
      normals[i] = glm::vec3(0.0f, 0.6f, 0.8f);
      colors[i] = {static_cast<std::uint8_t>(i), 100, 200, 255};
    }
    PointView view;
    view.positions = positions.data();
    view.count = seed.count;
    view.radii = radii.data();
    view.weights = weights.data();
    view.normals = normals.data();
    view.colors = colors.data();
    view.scalars = scalars.data();
    EncodedPayload enc;
    std::string error;
    if (!encodePointPayload(view, seed.box, seed.options, enc, error)) {
      std::fprintf(stderr, "make_corpus: point payload %s: %s\n", seed.name, error.c_str());
      std::exit(1);
    }
    Bytes prefix;
    append(prefix, enc.vertex_count);
    prefix.push_back(static_cast<std::uint8_t>((seed.options.keep_normals ? 1 : 0) |
                                               (seed.options.keep_colors ? 2 : 0) |
                                               (seed.options.keep_scalars ? 4 : 0)));
    prefix.insert(prefix.end(), {seed.box_index, 0, 0});
    put("point_payload", seed.name, cat({prefix, enc.bytes}));
  }
}

// Listings of snapshots that plan (fuzz_hdf5_plan.cpp): gas with every
// usual dataset, dark matter in double with an (N, 1) scalar, two types
// with a header, and named groups (one spelt out, not in the name table)
// with a named integer scalar.
void hdf5Seeds() {
  using tessera::Hdf5Class;
  struct Seed {
    const char* name;
    Hdf5Listing listing;
    Hdf5PointOptions options;
  };
  const auto column = [](const char* group, const char* name, std::uint64_t n, Hdf5Class c = Hdf5Class::kFloat,
                         std::uint32_t bytes = 4) {
    return Hdf5DatasetInfo{group, name, {n}, c, bytes};
  };
  const auto coordinates = [](const char* group, std::uint64_t n, std::uint32_t bytes) {
    return Hdf5DatasetInfo{group, "Coordinates", {n, 3}, Hdf5Class::kFloat, bytes};
  };
  std::vector<Seed> seeds;
  seeds.push_back({"gas",
                   {{"Header", "PartType0"},
                    {coordinates("PartType0", 1000, 4),
                     column("PartType0", "Density", 1000),
                     column("PartType0", "InternalEnergy", 1000),
                     column("PartType0", "Masses", 1000),
                     column("PartType0", "SmoothingLength", 1000),
                     {"PartType0", "Velocities", {1000, 3}, Hdf5Class::kFloat, 4}},
                    {1000, 0, 0, 0, 0, 0}},
                   {}});
  seeds.push_back({"dark_matter_double",
                   {{"PartType1"},
                    {coordinates("PartType1", 5000, 8),
                     {"PartType1", "Potential", {5000, 1}, Hdf5Class::kFloat, 8},
                     column("PartType1", "ParticleIDs", 5000, Hdf5Class::kInteger, 8)},
                    {}},
                   {}});
  seeds.push_back({"two_types",
                   {{"Header", "PartType1", "PartType2", "PartType4"},
                    {coordinates("PartType1", 300, 8), column("PartType1", "Masses", 300, Hdf5Class::kFloat, 8),
                     coordinates("PartType4", 20, 4), column("PartType4", "Masses", 20)},
                    {0, 300, 0, 0, 20, 0}},
                   {}});
  seeds.push_back({"named",
                   {{"Halo_000", "PartType1", "Tracers"},
                    {coordinates("Tracers", 7, 4), column("Tracers", "ParticleIDs", 7, Hdf5Class::kInteger, 4),
                     coordinates("Halo_000", 9, 8), column("Halo_000", "ParticleIDs", 9, Hdf5Class::kInteger, 4)},
                    {0, 9}},
                   {{"/Tracers", "Halo_000"}, "ParticleIDs"}});
  for (const Seed& seed : seeds) {
    const Bytes b = fuzz::encodeHdf5Listing(seed.listing, seed.options);
    // A seed the target decodes to what was meant, and that plans.
    Hdf5Listing listing;
    Hdf5PointOptions options;
    fuzz::Hdf5ListingDecoder(b.data(), b.size()).decode(listing, options);
    Hdf5ReadPlan plan;
    std::string error;
    if (fuzz::encodeHdf5Listing(listing, options) != b || !planHdf5Read(listing, options, plan, error)) {
      std::fprintf(stderr, "make_corpus: hdf5 listing %s does not plan: %s\n", seed.name, error.c_str());
      std::exit(1);
    }
    put("hdf5_plan", seed.name, b);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s <corpus directory> <source directory>\n", argv[0]);
    return 2;
  }
  g_root = argv[1];
  protocolSeeds();
  meshSeeds();
  textSeeds(argv[2]);
  datasetSeeds();
  pointSeeds();
  hdf5Seeds();
  return 0;
}

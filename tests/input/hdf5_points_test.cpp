// The HDF5 snapshot reader (input/hdf5_point_source.h) on files that libhdf5
// itself writes here, in Gadget's layout: values of float and double
// coordinates, scalars and smoothing lengths, groups streamed in order in
// any batch size, and refusals that name the file, the dataset and the
// reason; no HDF5 identifier is left open on any path.
#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "input/hdf5_point_source.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::errorOf;
using test::TempDir;

template <typename T>
hid_t memoryType();
template <>
hid_t memoryType<float>() {
  return H5T_NATIVE_FLOAT;
}
template <>
hid_t memoryType<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
hid_t memoryType<std::int32_t>() {
  return H5T_NATIVE_INT32;
}
template <>
hid_t memoryType<std::uint32_t>() {
  return H5T_NATIVE_UINT32;
}

// Writes a snapshot with the HDF5 C API, as a simulation code does: root
// groups made on first use, datasets of a given shape and stored type, and
// /Header attributes. Closed (everything flushed) by close() or the
// destructor.
class SnapshotWriter {
 public:
  explicit SnapshotWriter(const std::string& path)
      : file_(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT)) {
    EXPECT_GE(file_, 0) << path;
  }
  ~SnapshotWriter() { close(); }
  SnapshotWriter(const SnapshotWriter&) = delete;
  SnapshotWriter& operator=(const SnapshotWriter&) = delete;

  // /group/name of shape `dims` stored as `file_type`, from `values` (row
  // major). `chunk_rows` > 0: chunked in that many rows, deflated.
  template <typename T>
  void dataset(const std::string& group, const std::string& name, const std::vector<hsize_t>& dims,
               const std::vector<T>& values, hid_t file_type, hsize_t chunk_rows = 0) {
    const hid_t g = openGroup(group);
    const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    if (chunk_rows > 0) {
      std::vector<hsize_t> chunk = dims;
      chunk[0] = chunk_rows;
      H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
      H5Pset_deflate(dcpl, 6);
    }
    const hid_t d = H5Dcreate2(g, name.c_str(), file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    EXPECT_GE(d, 0) << group << "/" << name;
    if (!values.empty()) {
      EXPECT_GE(H5Dwrite(d, memoryType<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0);
    }
    H5Dclose(d);
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Gclose(g);
  }
  // Coordinates (N, 3) of N points given as x, y, z triples.
  template <typename T>
  void coordinates(const std::string& group, const std::vector<T>& xyz, hid_t file_type, hsize_t chunk_rows = 0) {
    dataset<T>(group, "Coordinates", {xyz.size() / 3, 3}, xyz, file_type, chunk_rows);
  }
  template <typename T>
  void column(const std::string& group, const std::string& name, const std::vector<T>& values, hid_t file_type) {
    dataset<T>(group, name, {values.size()}, values, file_type);
  }
  // A group with nothing in it.
  void group(const std::string& name) { H5Gclose(openGroup(name)); }
  // An attribute of /Header (made on first use).
  template <typename T>
  void header(const std::string& name, const std::vector<T>& values, hid_t file_type) {
    const hid_t g = openGroup("Header");
    const hsize_t n = values.size();
    const hid_t space = n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr);
    const hid_t a = H5Acreate2(g, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT);
    EXPECT_GE(H5Awrite(a, memoryType<T>(), values.data()), 0);
    H5Aclose(a);
    H5Sclose(space);
    H5Gclose(g);
  }
  void close() {
    if (file_ >= 0) H5Fclose(file_);
    file_ = -1;
  }

 private:
  hid_t openGroup(const std::string& name) {
    if (H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0) return H5Gopen2(file_, name.c_str(), H5P_DEFAULT);
    return H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  }
  hid_t file_ = -1;
};

// HDF5 identifiers of open files, datasets, groups, types and attributes in
// the process: the reader must leave none behind.
ssize_t openHdf5Objects() { return H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); }

PointBatch readAll(PointSource& source, std::size_t batch, std::vector<std::size_t>* sizes = nullptr) {
  PointBatch all, part;
  while (source.next(part, batch)) {
    EXPECT_LE(part.size(), batch);
    if (sizes != nullptr) sizes->push_back(part.size());
    all.positions.insert(all.positions.end(), part.positions.begin(), part.positions.end());
    all.scalars.insert(all.scalars.end(), part.scalars.begin(), part.scalars.end());
    all.radii.insert(all.radii.end(), part.radii.begin(), part.radii.end());
    EXPECT_TRUE(part.normals.empty() && part.colors.empty());
  }
  return all;
}

// The x, y, z triples of `n` points numbered from `first`: exact in float.
template <typename T>
std::vector<T> pointsFrom(int first, int n) {
  std::vector<T> xyz;
  for (int i = first; i < first + n; ++i) {
    xyz.insert(xyz.end(), {static_cast<T>(i), static_cast<T>(0.5 * i), static_cast<T>(-0.25 * i)});
  }
  return xyz;
}

TEST(Hdf5Points, ReadsFloatAndDoubleCoordinatesWithTheScalarAndSmoothingLength) {
  TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (const bool as_double : {false, true}) {
    const std::string path = dir.path(as_double ? "double.hdf5" : "float.hdf5");
    {
      SnapshotWriter w(path);
      const std::vector<float> xyz = {1.5f, 2.0f, -3.0f, nan, 0.0f, 0.0f, 4.0f, 5.0f, 6.25f, 7.0f, 8.0f, 9.0f};
      if (as_double) {
        w.coordinates("PartType0", std::vector<double>(xyz.begin(), xyz.end()), H5T_IEEE_F64LE);
      } else {
        w.coordinates("PartType0", xyz, H5T_IEEE_F32BE);  // big-endian: libhdf5 converts
      }
      w.column("PartType0", "Masses", std::vector<float>{9, 9, 9, 9}, H5T_IEEE_F32LE);  // Density comes first
      w.column("PartType0", "Density", std::vector<double>{0.5, 0.25, 1e300, 2.0}, H5T_IEEE_F64LE);
      w.column("PartType0", "SmoothingLength", std::vector<float>{0.125f, 1.0f, -1.0f, 0.75f}, H5T_IEEE_F32LE);
      w.column("PartType0", "ParticleIDs", std::vector<std::uint32_t>{1, 2, 3, 4}, H5T_STD_U32LE);
    }
    EXPECT_TRUE(isHdf5File(path));
    {
      auto source = openHdf5PointSource(path);
      EXPECT_EQ(source->scalarName(), "Density");
      EXPECT_TRUE(source->hasRadii());
      EXPECT_FALSE(source->hasNormals() || source->hasColors() || source->surfaceSamples());
      EXPECT_EQ(source->expectedPoints(), 4u);
      EXPECT_EQ(source->description(),
                path + " (HDF5 n-body snapshot: PartType0 4 points, scalar Density, radius SmoothingLength)");
      const PointBatch all = readAll(*source, 100);
      ASSERT_EQ(all.size(), 3u);  // the NaN one dropped
      EXPECT_EQ(all.positions[0], glm::dvec3(1.5, 2.0, -3.0));
      EXPECT_EQ(all.positions[1], glm::dvec3(4.0, 5.0, 6.25));
      EXPECT_EQ(all.positions[2], glm::dvec3(7.0, 8.0, 9.0));
      EXPECT_EQ(all.scalars, (std::vector<float>{0.5f, 3.0e38f, 2.0f}));  // past float: clamped
      EXPECT_EQ(all.radii, (std::vector<float>{0.125f, 0.0f, 0.75f}));    // negative: the default radius
      EXPECT_EQ(source->report().points, 3u);
      EXPECT_EQ(source->report().non_finite_dropped, 1u);
      EXPECT_EQ(source->report().bad_radius, 1u);
      EXPECT_EQ(source->progressDone(), 4u);
      EXPECT_FALSE(source->next(*std::make_unique<PointBatch>(), 10));
    }
    EXPECT_EQ(openHdf5Objects(), 0);
  }
}

// PartType1 (double, 5 points) then PartType4 (float, 3 points); an empty
// PartType2 and a group of another name are not read.
std::string twoGroups(const TempDir& dir, const std::string& name) {
  const std::string path = dir.path(name);
  SnapshotWriter w(path);
  w.coordinates("PartType4", pointsFrom<float>(100, 3), H5T_IEEE_F32LE);
  w.column("PartType4", "Masses", std::vector<float>{4, 5, 6}, H5T_IEEE_F32LE);
  w.column("PartType4", "Potential", std::vector<float>{-4, -5, -6}, H5T_IEEE_F32LE);
  w.coordinates("PartType1", pointsFrom<double>(0, 5), H5T_IEEE_F64LE);
  w.column("PartType1", "Masses", std::vector<double>{1, 1, 1, 2, 2}, H5T_IEEE_F64LE);
  w.group("PartType2");
  w.coordinates("Tracers", pointsFrom<float>(50, 2), H5T_IEEE_F32LE);
  w.header("NumPart_ThisFile", std::vector<std::uint32_t>{0, 5, 0, 0, 3, 0}, H5T_STD_U32LE);
  w.header("Redshift", std::vector<double>{0.5}, H5T_IEEE_F64LE);
  w.header("BoxSize", std::vector<double>{100.0}, H5T_IEEE_F64LE);
  return path;
}

TEST(Hdf5Points, StreamsGroupsInOrderInBatchesSmallerThanAGroup) {
  TempDir dir;
  const std::string path = twoGroups(dir, "snap.hdf5");
  auto source = openHdf5PointSource(path);
  EXPECT_EQ(source->scalarName(), "Masses");
  EXPECT_FALSE(source->hasRadii());
  EXPECT_EQ(source->expectedPoints(), 8u);
  EXPECT_EQ(source->description(),
            path +
                " (HDF5 n-body snapshot: PartType1 5 points, PartType4 3 points, scalar Masses, redshift 0.5, "
                "box 100)");
  PointBatch batch;
  std::vector<glm::dvec3> positions;
  std::vector<float> scalars;
  std::vector<std::uint64_t> done;
  while (source->next(batch, 2)) {
    EXPECT_EQ(batch.size(), 2u);  // full batches across the groups' border
    EXPECT_TRUE(batch.radii.empty());
    positions.insert(positions.end(), batch.positions.begin(), batch.positions.end());
    scalars.insert(scalars.end(), batch.scalars.begin(), batch.scalars.end());
    done.push_back(source->progressDone());
  }
  ASSERT_EQ(positions.size(), 8u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(positions[i], glm::dvec3(i, 0.5 * i, -0.25 * i)) << i;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(positions[5 + i], glm::dvec3(100 + i, 50 + 0.5 * i, -25 - 0.25 * i)) << i;
  EXPECT_EQ(scalars, (std::vector<float>{1, 1, 1, 2, 2, 4, 5, 6}));
  EXPECT_EQ(done, (std::vector<std::uint64_t>{2, 4, 6, 8}));
}

TEST(Hdf5Points, NamedGroupsAreReadInTheOrderGivenWithTheNamedScalar) {
  TempDir dir;
  const std::string path = twoGroups(dir, "snap.h5");
  {
    auto source = openHdf5PointSource(path, {{"PartType4", "/PartType1"}, "Masses"});
    const PointBatch all = readAll(*source, 3);
    ASSERT_EQ(all.size(), 8u);
    EXPECT_EQ(all.positions[0], glm::dvec3(100, 50, -25));
    EXPECT_EQ(all.positions[3], glm::dvec3(0, 0, 0));
    EXPECT_EQ(all.scalars, (std::vector<float>{4, 5, 6, 1, 1, 1, 2, 2}));
  }
  {
    auto source = openHdf5PointSource(path, {{"PartType4"}, "Potential"});
    EXPECT_EQ(source->scalarName(), "Potential");
    EXPECT_EQ(readAll(*source, 10).scalars, (std::vector<float>{-4, -5, -6}));
  }
  {
    auto source = openHdf5PointSource(path, {{"Tracers"}, ""});  // no PartType: NumPart_ThisFile says nothing of it
    EXPECT_FALSE(source->hasScalars() || source->hasRadii());
    EXPECT_EQ(readAll(*source, 10).positions, (std::vector<glm::dvec3>{{50, 25, -12.5}, {51, 25.5, -12.75}}));
  }
  const auto refusal = [&](const Hdf5PointOptions& options) {
    return errorOf([&] { openHdf5PointSource(path, options); });
  };
  EXPECT_EQ(refusal({{"PartType7"}, ""}),
            path + ": no group /PartType7 (the root's groups: Header, PartType1, PartType2, PartType4, Tracers)");
  EXPECT_EQ(refusal({{"PartType1", "/PartType1"}, ""}), path + ": the group /PartType1 is named twice");
  EXPECT_EQ(refusal({{"PartType2"}, ""}), path + ": /PartType2: no Coordinates dataset (its datasets: none)");
  EXPECT_EQ(refusal({{}, "Temperature"}),
            path + ": /PartType1: no dataset Temperature for the scalar (its datasets: Coordinates, Masses)");
  EXPECT_EQ(refusal({{"Tracers", "PartType4"}, ""}),
            path +
                ": the groups read differ in their scalar: /Tracers has none of Density, Masses, InternalEnergy, "
                "Potential, /PartType4 has Masses (read fewer groups, or name a scalar that every group has)");
  EXPECT_EQ(openHdf5Objects(), 0);
}

TEST(Hdf5Points, TheBatchSizeChangesNothing) {
  TempDir dir;
  const std::string path = dir.path("big.hdf5");
  {
    SnapshotWriter w(path);
    std::vector<float> gas = pointsFrom<float>(0, 1000), stars = pointsFrom<float>(5000, 300);
    for (std::size_t row = 0; row < 1000; row += 37) gas[row * 3 + row % 3] = std::numeric_limits<float>::infinity();
    std::vector<float> density(1000), h(1000), star_density(300), star_h(300);
    for (int i = 0; i < 1000; ++i) density[i] = 0.001f * i, h[i] = 1.0f + 0.01f * i;
    for (int i = 0; i < 300; ++i) star_density[i] = -1.0f * i, star_h[i] = 0.5f;
    w.coordinates("PartType0", gas, H5T_IEEE_F32LE, 64);  // chunked: hyperslabs cross chunks
    w.column("PartType0", "Density", density, H5T_IEEE_F32LE);
    w.column("PartType0", "SmoothingLength", h, H5T_IEEE_F32LE);
    w.coordinates("PartType4", stars, H5T_IEEE_F32LE);
    w.column("PartType4", "Density", star_density, H5T_IEEE_F32LE);
    w.column("PartType4", "SmoothingLength", star_h, H5T_IEEE_F32LE);
  }
  auto whole = openHdf5PointSource(path);
  const PointBatch reference = readAll(*whole, 1u << 20);
  ASSERT_EQ(reference.size(), 1300u - 28u);  // every 37th gas row (a coordinate infinite) dropped
  EXPECT_EQ(whole->report().non_finite_dropped, 28u);
  ASSERT_EQ(reference.scalars.size(), reference.size());
  ASSERT_EQ(reference.radii.size(), reference.size());
  for (const std::size_t batch : {1, 7, 64, 999, 1000, 1001}) {
    auto source = openHdf5PointSource(path);
    std::vector<std::size_t> sizes;
    const PointBatch all = readAll(*source, batch, &sizes);
    EXPECT_EQ(all.positions, reference.positions) << batch;
    EXPECT_EQ(all.scalars, reference.scalars) << batch;
    EXPECT_EQ(all.radii, reference.radii) << batch;
    EXPECT_EQ(sizes.size(), (reference.size() + batch - 1) / batch) << batch;  // full batches, NaNs or not
  }
}

TEST(Hdf5Points, MalformedSnapshotsAreRefusedNamingTheFileTheDatasetAndTheReason) {
  TempDir dir;
  const auto refusal = [&](const std::string& path) { return errorOf([&] { openHdf5PointSource(path); }); };
  const std::vector<float> ten = pointsFrom<float>(0, 10);

  const std::string text = dir.write("text.hdf5", "# x y z\n0 0 0\n");
  EXPECT_FALSE(isHdf5File(text));
  EXPECT_EQ(refusal(text), text + ": not an HDF5 file");
  const std::string missing = dir.path("missing.hdf5");
  EXPECT_FALSE(isHdf5File(missing));
  EXPECT_EQ(refusal(missing), missing + ": cannot open: No such file or directory");

  const std::string header_only = dir.path("header.hdf5");
  SnapshotWriter(header_only).header("Redshift", std::vector<double>{0.0}, H5T_IEEE_F64LE);
  EXPECT_EQ(refusal(header_only),
            header_only + ": no group PartType0..PartType5 with a Coordinates dataset (the root's groups: Header)");

  const std::string no_coordinates = dir.path("nocoords.hdf5");
  SnapshotWriter(no_coordinates).column("PartType1", "Masses", std::vector<float>{1, 2}, H5T_IEEE_F32LE);
  EXPECT_EQ(refusal(no_coordinates), no_coordinates + ": /PartType1: no Coordinates dataset (its datasets: Masses)");

  const std::string flat = dir.path("flat.hdf5");
  SnapshotWriter(flat).dataset("PartType1", "Coordinates", {1000, 2}, std::vector<float>(2000), H5T_IEEE_F32LE);
  EXPECT_EQ(refusal(flat), flat + ": /PartType1/Coordinates: shape (1000, 2), expected (N, 3)");

  const std::string integers = dir.path("int.hdf5");
  SnapshotWriter(integers).coordinates("PartType1", std::vector<std::int32_t>(30), H5T_STD_I32LE);
  EXPECT_EQ(refusal(integers),
            integers + ": /PartType1/Coordinates: 4-byte integer elements, expected float or double");

  const std::string short_scalar = dir.path("short.hdf5");
  {
    SnapshotWriter w(short_scalar);
    w.coordinates("PartType1", ten, H5T_IEEE_F32LE);
    w.column("PartType1", "Density", std::vector<float>(9), H5T_IEEE_F32LE);
  }
  EXPECT_EQ(refusal(short_scalar), short_scalar +
                                       ": /PartType1/Density: shape (9), expected (10) as "
                                       "/PartType1/Coordinates has 10 rows");

  const std::string lying_header = dir.path("numpart.hdf5");
  {
    SnapshotWriter w(lying_header);
    w.coordinates("PartType1", ten, H5T_IEEE_F32LE);
    w.header("NumPart_ThisFile", std::vector<std::int32_t>{0, 9, 0, 0, 0, 0}, H5T_STD_I32LE);
  }
  EXPECT_EQ(refusal(lying_header),
            lying_header + ": /PartType1/Coordinates: 10 points, but /Header NumPart_ThisFile[1] says 9");

  const std::string two_scalars = dir.path("scalars.hdf5");
  {
    SnapshotWriter w(two_scalars);
    w.coordinates("PartType0", ten, H5T_IEEE_F32LE);
    w.column("PartType0", "Density", std::vector<float>(10), H5T_IEEE_F32LE);
    w.coordinates("PartType1", ten, H5T_IEEE_F32LE);
    w.column("PartType1", "Masses", std::vector<float>(10), H5T_IEEE_F32LE);
  }
  EXPECT_EQ(refusal(two_scalars), two_scalars +
                                      ": the groups read differ in their scalar: /PartType0 has Density, "
                                      "/PartType1 has Masses (read fewer groups, or name a scalar that "
                                      "every group has)");

  const std::string one_radius = dir.path("radius.hdf5");
  {
    SnapshotWriter w(one_radius);
    w.coordinates("PartType0", ten, H5T_IEEE_F32LE);
    w.coordinates("PartType1", ten, H5T_IEEE_F32LE);
    w.column("PartType1", "SmoothingLength", std::vector<float>(10), H5T_IEEE_F32LE);
  }
  EXPECT_EQ(refusal(one_radius), one_radius +
                                     ": the groups read differ in their radius: /PartType1 has "
                                     "SmoothingLength, /PartType0 has none (read fewer groups)");

  const std::string empty = dir.path("empty.hdf5");
  SnapshotWriter(empty).dataset("PartType1", "Coordinates", {0, 3}, std::vector<float>{}, H5T_IEEE_F32LE);
  EXPECT_EQ(refusal(empty), empty + ": the groups read hold no points (PartType1 0)");

  const std::string all_nan = dir.path("nan.hdf5");
  SnapshotWriter(all_nan).coordinates("PartType1", std::vector<float>(6, std::nanf("")), H5T_IEEE_F32LE);
  const std::string nothing = errorOf([&] { readAll(*openHdf5PointSource(all_nan), 10); });
  EXPECT_EQ(nothing, all_nan + ": no point with finite coordinates (2 dropped)");
  EXPECT_EQ(openHdf5Objects(), 0);
}

TEST(Hdf5Points, AFileCutShortOrWithADamagedChunkIsRefused) {
  TempDir dir;
  const std::string path = dir.path("snap.hdf5");
  {
    SnapshotWriter w(path);
    w.coordinates("PartType1", pointsFrom<float>(0, 2000), H5T_IEEE_F32LE, 500);
    w.column("PartType1", "Density", std::vector<float>(2000, 1.0f), H5T_IEEE_F32LE);
  }
  const std::string cut = dir.path("cut.hdf5");
  std::filesystem::copy_file(path, cut);
  std::filesystem::resize_file(cut, std::filesystem::file_size(path) / 2);
  EXPECT_TRUE(isHdf5File(cut));  // the signature is still there
  // libhdf5 prints its error stack on stderr unless told not to; the reader
  // tells it, however an earlier test left it.
  H5Eset_auto2(H5E_DEFAULT, reinterpret_cast<H5E_auto2_t>(H5Eprint2), stderr);
  testing::internal::CaptureStderr();
  const std::string truncated = errorOf([&] { readAll(*openHdf5PointSource(cut), 100); });
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  EXPECT_EQ(truncated.rfind(cut + ": libhdf5 cannot open it: truncated file", 0), 0u) << truncated;

  // The third chunk of Coordinates (rows 1000..1499) overwritten: the file
  // opens, and reading fails at that chunk, naming the rows.
  haddr_t address = HADDR_UNDEF;
  hsize_t chunk_bytes = 0;
  {
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t d = H5Dopen2(file, "/PartType1/Coordinates", H5P_DEFAULT);
    const hsize_t origin[2] = {1000, 0};
    unsigned filter_mask = 0;
    ASSERT_GE(H5Dget_chunk_info_by_coord(d, origin, &filter_mask, &address, &chunk_bytes), 0);
    H5Dclose(d);
    H5Fclose(file);
  }
  {
    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(static_cast<std::streamoff>(address));
    const std::string garbage(chunk_bytes, '\xff');
    f.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  }
  auto source = openHdf5PointSource(path);
  PointBatch batch;
  std::uint64_t read = 0;
  const std::string damaged = errorOf([&] {
    while (source->next(batch, 700)) read += batch.size();
  });
  EXPECT_EQ(read, 700u);  // the first batch, rows 0..699, lies in the intact chunks
  EXPECT_EQ(damaged, path + ": /PartType1/Coordinates: cannot read rows 700..1399: inflate() failed");
  source.reset();
  EXPECT_EQ(openHdf5Objects(), 0);
}

// planHdf5Read() on listings no file written here could give.
TEST(Hdf5Plan, CountsThatWouldOverflowAreRefused) {
  Hdf5Listing listing;
  listing.groups = {"PartType0", "PartType1"};
  const std::uint64_t huge = std::uint64_t{1} << 61;
  listing.datasets = {{"PartType0", "Coordinates", {huge, 3}, Hdf5Class::kFloat, 4},
                      {"PartType1", "Coordinates", {huge, 3}, Hdf5Class::kFloat, 8}};
  Hdf5ReadPlan plan;
  std::string error;
  ASSERT_TRUE(planHdf5Read(listing, {}, plan, error)) << error;
  EXPECT_EQ(plan.points, 2 * huge);
  listing.datasets.push_back({"PartType2", "Coordinates", {huge, 3}, Hdf5Class::kFloat, 4});
  listing.datasets.push_back({"PartType3", "Coordinates", {~std::uint64_t{0}, 3}, Hdf5Class::kFloat, 4});
  listing.groups = {"PartType0", "PartType1", "PartType2"};
  EXPECT_FALSE(planHdf5Read(listing, {}, plan, error));
  EXPECT_EQ(error, "/PartType2/Coordinates: 2305843009213693952 rows: more than 2^62 points in all");
  listing.groups = {"PartType3"};
  EXPECT_FALSE(planHdf5Read(listing, {}, plan, error));
  EXPECT_EQ(error, "/PartType3/Coordinates: 18446744073709551615 rows: more than 2^62 points in all");
  EXPECT_EQ(plan.points, 2 * huge);  // a refusal leaves the plan as it was
}

}  // namespace
}  // namespace tessera

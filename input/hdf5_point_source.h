// Particles of an n-body or SPH snapshot in HDF5, Gadget's layout (GIZMO and
// Arepo write it too): root groups PartType0..PartType5, one per particle
// type, each with a dataset Coordinates of shape (N, 3) and per-particle
// datasets of length N beside it. Read as a PointSource: rows stream in
// hyperslabs of the batch size the caller asks for (the whole dataset is
// never in memory), group after group.
//
// The decisions (which groups, which scalar, whether every shape agrees) are
// made by planHdf5Read() from a listing of what the file holds; it needs no
// libhdf5, so the fuzz target tests/fuzz/fuzz_hdf5_plan.cpp runs it on any
// listing. The reader lists, plans, then reads what the plan names.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "input/point_source.h"

namespace tessera {

struct Hdf5PointOptions {
  // Root groups to read, in this order ("PartType1"; a leading '/' is
  // ignored). Empty: those of PartType0..PartType5 that hold datasets.
  std::vector<std::string> groups;
  // The dataset that gives each point's scalar. Empty: the first of Density,
  // Masses, InternalEnergy, Potential a group has (none when it has none).
  std::string scalar;
};

// How a dataset's elements are stored, as H5Tget_class gives it.
enum class Hdf5Class : std::uint8_t { kInteger, kFloat, kString, kCompound, kOther };

// One dataset of a group, as the reader lists it: /group/name, `dims` with
// one entry per dimension (slowest first, as HDF5 orders them), its element
// class and size in bytes.
struct Hdf5DatasetInfo {
  std::string group;
  std::string name;
  std::vector<std::uint64_t> dims;
  Hdf5Class type_class = Hdf5Class::kOther;
  std::uint32_t type_bytes = 0;
};

// What the reader found before reading any element.
struct Hdf5Listing {
  std::vector<std::string> groups;        // the root's groups, in name order
  std::vector<Hdf5DatasetInfo> datasets;  // the datasets of the groups that may be read
  // /Header's attribute NumPart_ThisFile (points of each PartType in this
  // file); empty when the file has none.
  std::vector<std::uint64_t> num_part_this_file;
};

struct Hdf5GroupPlan {
  std::string group;
  std::uint64_t points = 0;  // rows of its Coordinates
};

struct Hdf5ReadPlan {
  std::vector<Hdf5GroupPlan> groups;  // read in this order, none twice
  std::string scalar;                 // the dataset read as the scalar in every group; empty: none
  bool radii = false;                 // every group has SmoothingLength, read as the radius
  std::uint64_t points = 0;           // the groups' rows together
};

// Decides what to read from `listing`. False with `error` (naming the group
// and dataset, "/PartType1/Coordinates: shape (1000, 2), expected (N, 3)")
// when the file cannot be read as asked: a group or dataset missing, a shape
// or element type that is not a particle array's, groups that differ in
// their scalar or radius, or NumPart_ThisFile disagreeing with a length.
// Safe on any listing; `plan` is only assigned on success.
bool planHdf5Read(const Hdf5Listing& listing, const Hdf5PointOptions& options, Hdf5ReadPlan& plan, std::string& error);

// Whether the file begins with the HDF5 signature (\x89HDF\r\n\x1a\n at byte
// 0). A file with a user block (the signature at byte 512, 1024, ...) is not
// recognized here; openHdf5PointSource still reads it.
bool isHdf5File(const std::string& path);

// Opens a snapshot and plans the read. Coordinates (float or double) are
// taken in the file's length unit as metres; the scalar is read as float
// (NaN and infinities as 0, magnitudes past float's range clamped);
// SmoothingLength is the radius, in the same unit (NaN, infinite or negative
// ones: the default radius, counted in report().bad_radius). Points with a
// NaN or infinite coordinate are dropped and counted. Throws InputError
// naming the file, the group or dataset and the reason: here (a file cut
// short fails here, as libhdf5 checks its length on opening) and in next()
// (rows that cannot be read, such as a damaged compressed chunk, named by
// number). libhdf5's own error printing is turned off on the threads that
// call the source.
// Threads: one source belongs to one thread. Sources on different threads
// need a thread-safe libhdf5, which serializes the calls (Debian's is one:
// H5_HAVE_THREADSAFE).
std::unique_ptr<PointSource> openHdf5PointSource(const std::string& path, const Hdf5PointOptions& options = {});

}  // namespace tessera

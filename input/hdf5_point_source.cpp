// HDF5 n-body snapshots as point sources (hdf5_point_source.h): the file's
// groups and dataset shapes are listed through the HDF5 C API, planHdf5Read()
// decides what to read, and rows are read in hyperslabs of the batch size.
// Layout: the HDF5 snapshot format of GADGET-2's user guide (Springel, 2005).
// Cost: O(points) time, O(batch) memory; one pass over the groups' metadata
// at open.
#include "input/hdf5_point_source.h"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <utility>

namespace tessera {

// ---- The plan: no libhdf5 below until the reader ------------------------

namespace {

constexpr const char* kDefaultScalars[] = {"Density", "Masses", "InternalEnergy", "Potential"};
constexpr const char* kRadius = "SmoothingLength";
constexpr const char* kCoordinates = "Coordinates";
// Beyond this the sums of lengths could overflow; no file holds that many.
constexpr std::uint64_t kMaxPoints = std::uint64_t{1} << 62;

std::string shapeOf(const std::vector<std::uint64_t>& dims) {
  std::string s = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + ")";
}

std::string typeOf(const Hdf5DatasetInfo& d) {
  switch (d.type_class) {
    case Hdf5Class::kInteger:
      return std::to_string(d.type_bytes) + "-byte integer";
    case Hdf5Class::kFloat:
      return std::to_string(d.type_bytes) + "-byte float";
    case Hdf5Class::kString:
      return "string";
    case Hdf5Class::kCompound:
      return "compound";
    case Hdf5Class::kOther:
      break;
  }
  return "non-numeric";
}

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s.empty() ? "none" : s;
}

const Hdf5DatasetInfo* findDataset(const Hdf5Listing& listing, const std::string& group, const std::string& name) {
  for (const Hdf5DatasetInfo& d : listing.datasets) {
    if (d.group == group && d.name == name) return &d;
  }
  return nullptr;
}

std::vector<std::string> datasetsOf(const Hdf5Listing& listing, const std::string& group) {
  std::vector<std::string> names;
  for (const Hdf5DatasetInfo& d : listing.datasets) {
    if (d.group == group) names.push_back(d.name);
  }
  return names;
}

// A per-particle quantity beside Coordinates of `rows` rows: shape (N) or
// (N, 1), numbers.
bool checkColumn(const Hdf5DatasetInfo& d, std::uint64_t rows, std::string& error) {
  const std::string where = "/" + d.group + "/" + d.name + ": ";
  const bool shape_ok = (d.dims.size() == 1 || (d.dims.size() == 2 && d.dims[1] == 1)) && d.dims[0] == rows;
  if (!shape_ok) {
    error = where + "shape " + shapeOf(d.dims) + ", expected (" + std::to_string(rows) + ") as /" + d.group + "/" +
            kCoordinates + " has " + std::to_string(rows) + " rows";
    return false;
  }
  const bool numeric = (d.type_class == Hdf5Class::kFloat && (d.type_bytes == 4 || d.type_bytes == 8)) ||
                       (d.type_class == Hdf5Class::kInteger && d.type_bytes >= 1 && d.type_bytes <= 8);
  if (!numeric) {
    error = where + typeOf(d) + " elements, expected float, double or an integer type";
    return false;
  }
  return true;
}

}  // namespace

bool planHdf5Read(const Hdf5Listing& listing, const Hdf5PointOptions& options, Hdf5ReadPlan& plan, std::string& error) {
  Hdf5ReadPlan p;  // `plan` stays as it was unless all is well
  const auto exists = [&](const std::string& g) {
    return std::find(listing.groups.begin(), listing.groups.end(), g) != listing.groups.end();
  };
  std::vector<std::string> groups;
  if (!options.groups.empty()) {
    for (std::string g : options.groups) {
      if (!g.empty() && g[0] == '/') g.erase(0, 1);
      if (!exists(g)) {
        error = "no group /" + g + " (the root's groups: " + joined(listing.groups) + ")";
        return false;
      }
      if (std::find(groups.begin(), groups.end(), g) != groups.end()) {
        error = "the group /" + g + " is named twice";
        return false;
      }
      groups.push_back(g);
    }
  } else {
    // Writers leave out the types a run has no particles of; an empty group
    // is read as none.
    for (int k = 0; k < 6; ++k) {
      const std::string g = "PartType" + std::to_string(k);
      if (exists(g) && !datasetsOf(listing, g).empty()) groups.push_back(g);
    }
    if (groups.empty()) {
      error = "no group PartType0..PartType5 with a Coordinates dataset (the root's groups: " + joined(listing.groups) +
              ")";
      return false;
    }
  }

  bool radii = false;  // the first group's choice, which the others must share
  for (std::size_t i = 0; i < groups.size(); ++i) {
    const std::string& g = groups[i];
    const Hdf5DatasetInfo* c = findDataset(listing, g, kCoordinates);
    if (c == nullptr) {
      error = "/" + g + ": no Coordinates dataset (its datasets: " + joined(datasetsOf(listing, g)) + ")";
      return false;
    }
    if (c->dims.size() != 2 || c->dims[1] != 3) {
      error = "/" + g + "/Coordinates: shape " + shapeOf(c->dims) + ", expected (N, 3)";
      return false;
    }
    if (c->type_class != Hdf5Class::kFloat || (c->type_bytes != 4 && c->type_bytes != 8)) {
      error = "/" + g + "/Coordinates: " + typeOf(*c) + " elements, expected float or double";
      return false;
    }
    const std::uint64_t rows = c->dims[0];
    if (rows > kMaxPoints - p.points) {
      error = "/" + g + "/Coordinates: " + std::to_string(rows) + " rows: more than 2^62 points in all";
      return false;
    }
    // NumPart_ThisFile counts PartType<k> at index k.
    if (g.size() == 9 && g.compare(0, 8, "PartType") == 0 && g[8] >= '0' && g[8] <= '9') {
      const std::size_t k = static_cast<std::size_t>(g[8] - '0');
      if (k < listing.num_part_this_file.size() && listing.num_part_this_file[k] != rows) {
        error = "/" + g + "/Coordinates: " + std::to_string(rows) + " points, but /Header NumPart_ThisFile[" +
                std::to_string(k) + "] says " + std::to_string(listing.num_part_this_file[k]);
        return false;
      }
    }

    std::string scalar;
    if (!options.scalar.empty()) {
      if (findDataset(listing, g, options.scalar) == nullptr) {
        error = "/" + g + ": no dataset " + options.scalar +
                " for the scalar (its datasets: " + joined(datasetsOf(listing, g)) + ")";
        return false;
      }
      scalar = options.scalar;
    } else {
      for (const char* s : kDefaultScalars) {
        if (findDataset(listing, g, s) != nullptr) {
          scalar = s;
          break;
        }
      }
    }
    const Hdf5DatasetInfo* r = findDataset(listing, g, kRadius);
    if (i == 0) {
      p.scalar = scalar;
      radii = r != nullptr;
    } else if (scalar != p.scalar) {
      const auto said = [&](const std::string& s) {
        return s.empty() ? "none of Density, Masses, InternalEnergy, Potential" : s;
      };
      error = "the groups read differ in their scalar: /" + groups[0] + " has " + said(p.scalar) + ", /" + g + " has " +
              said(scalar) + " (read fewer groups, or name a scalar that every group has)";
      return false;
    } else if ((r != nullptr) != radii) {
      error = "the groups read differ in their radius: /" + (radii ? groups[0] : g) + " has SmoothingLength, /" +
              (radii ? g : groups[0]) + " has none (read fewer groups)";
      return false;
    }
    if (!scalar.empty() && !checkColumn(*findDataset(listing, g, scalar), rows, error)) return false;
    if (r != nullptr && !checkColumn(*r, rows, error)) return false;
    p.groups.push_back({g, rows});
    p.points += rows;
  }
  p.radii = radii;
  if (p.points == 0) {
    std::string counts;
    for (const Hdf5GroupPlan& g : p.groups) counts += (counts.empty() ? "" : ", ") + g.group + " 0";
    error = "the groups read hold no points (" + counts + ")";
    return false;
  }
  plan = std::move(p);
  return true;
}

// ---- The reader --------------------------------------------------------------

namespace {

// One HDF5 identifier, closed with the function of its kind when the holder
// goes (every path, exceptions included). Invalid (negative) ids are not closed.
class Hid {
 public:
  Hid() = default;
  Hid(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Hid() { reset(); }
  Hid(Hid&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      close_ = o.close_;
    }
    return *this;
  }
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  bool valid() const { return id_ >= 0; }
  hid_t get() const { return id_; }
  void reset() {
    if (id_ >= 0) close_(id_);
    id_ = H5I_INVALID_HID;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  herr_t (*close_)(hid_t) = nullptr;
};

// The most specific message on libhdf5's error stack, e.g. "truncated file:
// eof = 2048, ...". Call it right after the call that failed: every later
// call, a close included, clears the stack.
std::string hdf5Reason() {
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* e, void* data) -> herr_t {
        if (n == 0 && e->desc != nullptr) *static_cast<std::string*>(data) = e->desc;
        return 0;
      },
      &reason);
  return reason.empty() ? "unknown libhdf5 error" : reason;
}

// Errors come back as InputError, not printed on stderr by libhdf5. A
// thread-safe libhdf5 keeps this setting per thread.
void silenceHdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// The names of the links in a group, in name order.
std::vector<std::string> linkNames(hid_t group) {
  H5G_info_t info{};
  if (H5Gget_info(group, &info) < 0) return {};
  std::vector<std::string> names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t n = H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (n <= 0) continue;
    std::string name(static_cast<std::size_t>(n), '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size() + 1, H5P_DEFAULT);
    names.push_back(std::move(name));
  }
  return names;
}

// The object a link names, or an invalid holder where the link dangles.
Hid openObject(hid_t group, const std::string& name) { return {H5Oopen(group, name.c_str(), H5P_DEFAULT), H5Oclose}; }

Hdf5DatasetInfo describe(hid_t dataset, const std::string& group, const std::string& name) {
  Hdf5DatasetInfo d;
  d.group = group;
  d.name = name;
  const Hid space(H5Dget_space(dataset), H5Sclose);
  const int rank = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
  if (rank > 0) {
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    d.dims.assign(dims.begin(), dims.end());
  }
  const Hid type(H5Dget_type(dataset), H5Tclose);
  if (type.valid()) {
    switch (H5Tget_class(type.get())) {
      case H5T_INTEGER:
        d.type_class = Hdf5Class::kInteger;
        break;
      case H5T_FLOAT:
        d.type_class = Hdf5Class::kFloat;
        break;
      case H5T_STRING:
        d.type_class = Hdf5Class::kString;
        break;
      case H5T_COMPOUND:
        d.type_class = Hdf5Class::kCompound;
        break;
      default:
        d.type_class = Hdf5Class::kOther;
    }
    d.type_bytes = static_cast<std::uint32_t>(H5Tget_size(type.get()));
  }
  return d;
}

// An attribute of /Header as numbers of type `mem_type`; empty when absent.
// False, with `why`, when it is there and cannot be read as such.
template <typename T>
bool headerAttribute(hid_t file, const char* name, hid_t mem_type, std::vector<T>& out, std::string& why) {
  out.clear();
  if (H5Lexists(file, "Header", H5P_DEFAULT) <= 0 || H5Aexists_by_name(file, "Header", name, H5P_DEFAULT) <= 0) {
    return true;
  }
  const Hid attribute(H5Aopen_by_name(file, "Header", name, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attribute.valid()) {
    why = hdf5Reason();
    return false;
  }
  const Hid space(H5Aget_space(attribute.get()), H5Sclose);
  const hssize_t n = space.valid() ? H5Sget_simple_extent_npoints(space.get()) : -1;
  if (n < 0 || n > 64) {  // a header attribute has a handful of values
    why = std::to_string(n) + " values";
    return false;
  }
  out.resize(static_cast<std::size_t>(n));
  if (n > 0 && H5Aread(attribute.get(), mem_type, out.data()) < 0) {
    why = hdf5Reason();
    out.clear();
    return false;
  }
  return true;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

class Hdf5PointSource final : public PointSource {
 public:
  explicit Hdf5PointSource(std::string path) : path_(std::move(path)) {}

  // Opens the file, lists it and plans the read; throws InputError.
  void open(const Hdf5PointOptions& options) {
    silenceHdf5();
    if (!std::ifstream(path_, std::ios::binary)) fail(std::string("cannot open: ") + std::strerror(errno));
    if (!isHdf5File(path_) && H5Fis_hdf5(path_.c_str()) <= 0) fail("not an HDF5 file");
    file_ = Hid(H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!file_.valid()) fail("libhdf5 cannot open it: " + hdf5Reason());

    Hdf5Listing listing;
    for (const std::string& name : linkNames(file_.get())) {
      const Hid object = openObject(file_.get(), name);
      if (object.valid() && H5Iget_type(object.get()) == H5I_GROUP) listing.groups.push_back(name);
    }
    std::vector<std::string> candidates = options.groups;
    for (std::string& g : candidates) {
      if (!g.empty() && g[0] == '/') g.erase(0, 1);
    }
    if (candidates.empty()) {
      for (int k = 0; k < 6; ++k) candidates.push_back("PartType" + std::to_string(k));
    }
    for (const std::string& g : candidates) {
      if (std::find(listing.groups.begin(), listing.groups.end(), g) == listing.groups.end()) continue;
      const Hid group(H5Gopen2(file_.get(), g.c_str(), H5P_DEFAULT), H5Gclose);
      if (!group.valid()) fail("/" + g + ": cannot open the group: " + hdf5Reason());
      for (const std::string& name : linkNames(group.get())) {
        const Hid object = openObject(group.get(), name);
        if (object.valid() && H5Iget_type(object.get()) == H5I_DATASET) {
          listing.datasets.push_back(describe(object.get(), g, name));
        }
      }
    }
    std::string why;
    if (!headerAttribute(file_.get(), "NumPart_ThisFile", H5T_NATIVE_UINT64, listing.num_part_this_file, why)) {
      fail("/Header NumPart_ThisFile: cannot be read as particle counts: " + why);
    }
    // Only for the description: a header that lacks them or holds something
    // else is no reason to refuse the particles.
    headerAttribute(file_.get(), "Redshift", H5T_NATIVE_DOUBLE, redshift_, why);
    headerAttribute(file_.get(), "BoxSize", H5T_NATIVE_DOUBLE, box_size_, why);

    std::string error;
    if (!planHdf5Read(listing, options, plan_, error)) fail(error);
  }

  bool next(PointBatch& out, std::size_t max_points) override {
    silenceHdf5();  // this may be another thread than open()'s
    out.clear();
    max_points = std::max<std::size_t>(max_points, 1);
    while (out.size() < max_points && group_ < plan_.groups.size()) {
      if (!coordinates_.valid()) openGroup();
      const std::uint64_t rows = plan_.groups[group_].points;
      if (row_ == rows) {
        closeGroup();
        ++group_;
        continue;
      }
      const std::uint64_t count = std::min<std::uint64_t>(rows - row_, max_points - out.size());
      readRows(count, out);
      row_ += count;
      done_ += count;
    }
    if (group_ == plan_.groups.size() && report_.points == 0) {
      fail("no point with finite coordinates (" + std::to_string(report_.non_finite_dropped) + " dropped)");
    }
    return out.size() > 0;
  }
  bool hasNormals() const override { return false; }
  bool hasColors() const override { return false; }
  bool hasRadii() const override { return plan_.radii; }
  std::string scalarName() const override { return plan_.scalar; }
  std::uint64_t expectedPoints() const override { return plan_.points; }
  std::uint64_t progressDone() const override { return done_; }
  const PointReport& report() const override { return report_; }
  std::string description() const override {
    std::string s = path_ + " (HDF5 n-body snapshot: ";
    for (std::size_t i = 0; i < plan_.groups.size(); ++i) {
      s += (i ? ", " : "") + plan_.groups[i].group + " " + std::to_string(plan_.groups[i].points) + " points";
    }
    if (!plan_.scalar.empty()) s += ", scalar " + plan_.scalar;
    if (plan_.radii) s += ", radius SmoothingLength";
    if (redshift_.size() == 1) s += ", redshift " + number(redshift_[0]);
    if (!box_size_.empty()) {
      s += ", box ";
      for (std::size_t i = 0; i < box_size_.size(); ++i) s += (i ? " x " : "") + number(box_size_[i]);
    }
    return s + ")";
  }
  // Particles of a simulation sample a density, not a surface.
  bool surfaceSamples() const override { return false; }

 private:
  [[noreturn]] void fail(const std::string& why) const { throw InputError(path_ + ": " + why); }

  std::string datasetPath(const std::string& name) const { return "/" + plan_.groups[group_].group + "/" + name; }

  Hid openDataset(const std::string& name) const {
    Hid d(H5Dopen2(file_.get(), datasetPath(name).c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.valid()) fail(datasetPath(name) + ": cannot open: " + hdf5Reason());
    return d;
  }

  void openGroup() {
    coordinates_ = openDataset(kCoordinates);
    if (!plan_.scalar.empty()) scalar_ = openDataset(plan_.scalar);
    if (plan_.radii) radius_ = openDataset(kRadius);
    row_ = 0;
  }
  void closeGroup() {
    coordinates_.reset();
    scalar_.reset();
    radius_.reset();
  }

  // Rows [row_, row_ + count) of `dataset` (its own rank: (N), (N, 1) or
  // (N, 3)) into `buffer` as doubles.
  void readSlab(const Hid& dataset, const std::string& name, std::uint64_t count, std::vector<double>& buffer) const {
    const Hid space(H5Dget_space(dataset.get()), H5Sclose);
    const int rank = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
    std::array<hsize_t, 2> dims{}, start{row_, 0}, size{count, 1};
    std::string reason = "the dataset's rank changed";
    if (rank == 1 || rank == 2) {
      H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
      if (rank == 2) size[1] = dims[1];
      buffer.resize(static_cast<std::size_t>(size[0] * size[1]));
      const hsize_t elements = buffer.size();
      const Hid memory(H5Screate_simple(1, &elements, nullptr), H5Sclose);
      if (memory.valid() &&
          H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, size.data(), nullptr) >= 0 &&
          H5Dread(dataset.get(), H5T_NATIVE_DOUBLE, memory.get(), space.get(), H5P_DEFAULT, buffer.data()) >= 0) {
        return;
      }
      reason = hdf5Reason();  // now: closing `memory` clears libhdf5's error stack
    }
    fail(datasetPath(name) + ": cannot read rows " + std::to_string(row_) + ".." + std::to_string(row_ + count - 1) +
         ": " + reason);
  }

  void readRows(std::uint64_t count, PointBatch& out) {
    readSlab(coordinates_, kCoordinates, count, coords_);
    if (scalar_.valid()) readSlab(scalar_, plan_.scalar, count, scalars_);
    if (radius_.valid()) readSlab(radius_, kRadius, count, radii_);
    for (std::size_t i = 0; i < count; ++i) {
      const glm::dvec3 p(coords_[i * 3], coords_[i * 3 + 1], coords_[i * 3 + 2]);
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        ++report_.non_finite_dropped;
        continue;
      }
      out.positions.push_back(p);
      if (scalar_.valid()) {
        const double s = scalars_[i];
        out.scalars.push_back(std::isfinite(s) ? static_cast<float>(std::clamp(s, -3.0e38, 3.0e38)) : 0.0f);
      }
      if (radius_.valid()) {
        double r = radii_[i];
        if (!(r >= 0.0 && r <= 3.0e38)) {  // NaN, negative, infinite or past float
          ++report_.bad_radius;
          r = 0.0;  // the builder's default radius
        }
        out.radii.push_back(static_cast<float>(r));
      }
      ++report_.points;
    }
  }

  std::string path_;
  Hid file_;  // declared before the datasets: closed after them
  Hdf5ReadPlan plan_;
  std::vector<double> redshift_, box_size_;
  std::size_t group_ = 0;  // plan_.groups index being read
  std::uint64_t row_ = 0;  // next row of that group
  Hid coordinates_, scalar_, radius_;
  std::vector<double> coords_, scalars_, radii_;  // one batch's rows
  std::uint64_t done_ = 0;
  PointReport report_;
};

}  // namespace

bool isHdf5File(const std::string& path) {
  static constexpr char kSignature[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  std::ifstream in(path, std::ios::binary);
  char head[8] = {};
  return in.read(head, sizeof head) && std::memcmp(head, kSignature, sizeof head) == 0;
}

std::unique_ptr<PointSource> openHdf5PointSource(const std::string& path, const Hdf5PointOptions& options) {
  auto source = std::make_unique<Hdf5PointSource>(path);
  source->open(options);
  return source;
}

}  // namespace tessera

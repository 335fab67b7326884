// Fuzz target: the HDF5 reader's own decisions, planHdf5Read()
// (input/hdf5_point_source.h), on a listing and read options decoded from
// the bytes (tests/fuzz/hdf5_plan_fuzz.h gives the form). libhdf5 itself is
// not run: it parses the file, and this target checks what Tessera makes of
// what it reports. Checked: a refusal has a reason and leaves the plan as it
// was; an accepted plan reads groups that exist, once each, in the order
// asked (PartType0..5 upwards by default), each with Coordinates (N, 3) of
// float or double and N as NumPart_ThisFile says, a scalar and a radius
// that every group has with N rows, and counts that add up without
// overflow; planning twice gives the same plan.
#include <algorithm>
#include <string>

#include "tests/fuzz/fuzz_util.h"
#include "tests/fuzz/hdf5_plan_fuzz.h"

namespace {

using namespace tessera;

const Hdf5DatasetInfo* find(const Hdf5Listing& listing, const std::string& group, const std::string& name) {
  for (const Hdf5DatasetInfo& d : listing.datasets) {
    if (d.group == group && d.name == name) return &d;
  }
  return nullptr;
}

void checkColumn(const Hdf5DatasetInfo* d, std::uint64_t rows) {
  FUZZ_CHECK(d != nullptr);
  FUZZ_CHECK(d->dims.size() == 1 || (d->dims.size() == 2 && d->dims[1] == 1));
  FUZZ_CHECK(d->dims[0] == rows);
  FUZZ_CHECK(d->type_class == Hdf5Class::kFloat || d->type_class == Hdf5Class::kInteger);
}

bool samePlan(const Hdf5ReadPlan& a, const Hdf5ReadPlan& b) {
  if (a.scalar != b.scalar || a.radii != b.radii || a.points != b.points || a.groups.size() != b.groups.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.groups.size(); ++i) {
    if (a.groups[i].group != b.groups[i].group || a.groups[i].points != b.groups[i].points) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Hdf5Listing listing;
  Hdf5PointOptions options;
  fuzz::Hdf5ListingDecoder(data, size).decode(listing, options);

  Hdf5ReadPlan plan;
  plan.scalar = "untouched";
  plan.points = 7;
  const Hdf5ReadPlan before = plan;
  std::string error;
  const bool ok = planHdf5Read(listing, options, plan, error);
  if (!ok) {
    FUZZ_CHECK(!error.empty());
    FUZZ_CHECK(samePlan(plan, before));
    return 0;
  }

  FUZZ_CHECK(!plan.groups.empty());
  std::vector<std::string> asked = options.groups;
  for (std::string& g : asked) {
    if (!g.empty() && g[0] == '/') g.erase(0, 1);
  }
  if (!asked.empty()) {
    FUZZ_CHECK(plan.groups.size() == asked.size());
    for (std::size_t i = 0; i < asked.size(); ++i) FUZZ_CHECK(plan.groups[i].group == asked[i]);
  } else {
    for (std::size_t i = 0; i < plan.groups.size(); ++i) {
      const std::string& g = plan.groups[i].group;
      FUZZ_CHECK(g.size() == 9 && g.compare(0, 8, "PartType") == 0 && g[8] >= '0' && g[8] <= '5');
      FUZZ_CHECK(i == 0 || plan.groups[i - 1].group < g);
    }
  }
  if (!options.scalar.empty()) FUZZ_CHECK(plan.scalar == options.scalar);
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < plan.groups.size(); ++i) {
    const Hdf5GroupPlan& p = plan.groups[i];
    FUZZ_CHECK(std::count(listing.groups.begin(), listing.groups.end(), p.group) > 0);
    for (std::size_t j = 0; j < i; ++j) FUZZ_CHECK(plan.groups[j].group != p.group);
    const Hdf5DatasetInfo* c = find(listing, p.group, "Coordinates");
    FUZZ_CHECK(c != nullptr && c->dims.size() == 2 && c->dims[1] == 3 && c->dims[0] == p.points);
    FUZZ_CHECK(c->type_class == Hdf5Class::kFloat && (c->type_bytes == 4 || c->type_bytes == 8));
    if (p.group.size() == 9 && p.group.compare(0, 8, "PartType") == 0 && p.group[8] >= '0' && p.group[8] <= '9') {
      const std::size_t k = static_cast<std::size_t>(p.group[8] - '0');
      if (k < listing.num_part_this_file.size()) FUZZ_CHECK(listing.num_part_this_file[k] == p.points);
    }
    if (!plan.scalar.empty()) checkColumn(find(listing, p.group, plan.scalar), p.points);
    const Hdf5DatasetInfo* r = find(listing, p.group, "SmoothingLength");
    FUZZ_CHECK((r != nullptr) == plan.radii);
    if (plan.radii) checkColumn(r, p.points);
    FUZZ_CHECK(p.points <= (std::uint64_t{1} << 62) - total);
    total += p.points;
  }
  FUZZ_CHECK(total == plan.points && total > 0);

  Hdf5ReadPlan again;
  FUZZ_CHECK(planHdf5Read(listing, options, again, error) && samePlan(again, plan));
  return 0;
}

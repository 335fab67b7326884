// Normals of a coarse level that match its own triangles. A level of detail
// keeps a subset of the finer level's vertices with their normals, which
// were made for the finer triangles around them: on a level that collapsed
// a bumpy region into a few large triangles they shade those triangles by
// bumps that are no longer there. For a dataset whose normals the builder
// computed (the input had none), each coarse level's normals are computed
// again from its own triangles by the same crease-angle rule, except on the
// level's open border (edges with one triangle, by position): there the
// node meets its neighbours, whose levels keep the same vertices, so those
// keep their normals and no seam of shading opens between nodes.
#pragma once

#include "common/crease_normals.h"
#include "common/mesh.h"

namespace tessera::builder {

// `level` must have normals. Rewelds it (vertices split where the rule
// splits them); triangles keep their order and corners. O(triangles).
void refreshLevelNormals(Mesh& level, const CreaseNormalRule& rule);

}  // namespace tessera::builder

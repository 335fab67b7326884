// The table of tile-scene kinds: which kind draws the tile for which scene
// options. No GL and no MPI: choosing and making a scene touches neither
// (init() does).
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "server/tile_scene.h"

namespace tessera {
namespace {

TEST(TileSceneKinds, AMeshOrThePlantIsDrawnInMemory) {
  TileSceneOptions options;
  EXPECT_STREQ(chooseTileSceneKind(options).name, "mesh");
  options.source.mesh_path = "model.ply";
  EXPECT_STREQ(chooseTileSceneKind(options).name, "mesh");
}

TEST(TileSceneKinds, ADatasetIsDrawnOutOfCoreEvenWithAMeshGiven) {
  TileSceneOptions options;
  options.dataset.dataset_dir = "plant.tess";
  EXPECT_STREQ(chooseTileSceneKind(options).name, "dataset");
  options.source.mesh_path = "model.ply";
  EXPECT_STREQ(chooseTileSceneKind(options).name, "dataset");
}

TEST(TileSceneKinds, TheEmbreeRendererRayTracesASceneInMemory) {
  TileSceneOptions options;
  options.renderer = TileRenderer::kEmbree;
  EXPECT_STREQ(chooseTileSceneKind(options).name, "traced-mesh");
  options.source.mesh_path = "model.ply";
  EXPECT_STREQ(chooseTileSceneKind(options).name, "traced-mesh");
}

TEST(TileSceneKinds, ADatasetUnderTheEmbreeRendererIsRayTracedOutOfCore) {
  TileSceneOptions options;
  options.dataset.dataset_dir = "plant.tess";
  EXPECT_STREQ(chooseTileSceneKind(options).name, "dataset") << "GL draws a dataset";
  options.renderer = TileRenderer::kEmbree;
  EXPECT_STREQ(chooseTileSceneKind(options).name, "traced-dataset");
  options.source.mesh_path = "model.ply";
  EXPECT_STREQ(chooseTileSceneKind(options).name, "traced-dataset") << "a dataset replaces the mesh";
}

TEST(TileSceneKinds, NamesAreUniqueAndTheLastKindTakesAnything) {
  std::set<std::string> names;
  for (const TileSceneKind* kind : tileSceneKinds()) {
    ASSERT_NE(kind, nullptr);
    ASSERT_NE(kind->applies, nullptr);
    ASSERT_NE(kind->make, nullptr);
    EXPECT_TRUE(names.insert(kind->name).second) << "two kinds are named " << kind->name;
  }
  ASSERT_FALSE(tileSceneKinds().empty());
  TileSceneOptions options;
  options.dataset.dataset_dir = "plant.tess";
  EXPECT_TRUE(tileSceneKinds().back()->applies(options));
}

TEST(TileSceneKinds, EveryKindMakesAScene) {
  for (TileRenderer renderer : {TileRenderer::kGl, TileRenderer::kEmbree}) {
    TileSceneOptions options;
    options.renderer = renderer;
    for (const TileSceneKind* kind : tileSceneKinds()) {
      EXPECT_NE(kind->make(options, 0), nullptr) << kind->name << " under " << tileRendererName(renderer);
    }
  }
}

}  // namespace
}  // namespace tessera

# Sources of the 'io' area (see docs/ARCHITECTURE.md). Only npy_torch.cpp uses LibTorch; the rest
# also builds into the libFuzzer targets (fuzz/).
target_sources(spa_core PRIVATE
  read_budget.cpp
  npy.cpp
  npz.cpp
  npy_torch.cpp
  pickle.cpp
  ply.cpp
  obj.cpp
  image_io.cpp
  mesh_io.cpp
)

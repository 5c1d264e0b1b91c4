target_sources(spa_core PRIVATE
  error.cpp
  fs.cpp
  json.cpp
  log.cpp
  mesh.cpp
  progress.cpp
  runtime.cpp
)

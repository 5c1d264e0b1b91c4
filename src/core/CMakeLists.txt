target_sources(spa_core PRIVATE
  error.cpp
  fs.cpp
  hash.cpp
  huge_pages.cpp
  json.cpp
  log.cpp
  mesh.cpp
  progress.cpp
  runtime.cpp
)

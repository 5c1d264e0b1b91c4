// A small HTTP/1.1 server for `spa view`: GET / HEAD of static files under one folder, plus
// named files mapped to /files/<i>/<name>; a thread per connection, Connection: close, bound to
// 127.0.0.1 only. Enough for a browser to load the viewer and its .glb files.
#pragma once
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace spa::cli {

// The built viewer: $SPA_WEB_DIR, else web/dist of the source tree (scripts/setup.sh --web builds it).
std::filesystem::path default_web_dir();

class StaticServer {
 public:
  // Binds 127.0.0.1:port (0: a free port); throws spa::Error naming the port on failure.
  StaticServer(std::filesystem::path root, std::vector<std::filesystem::path> files, int port);
  ~StaticServer();
  int port() const { return port_; }
  // The URL path of files[i] (for the viewer's ?a= / ?b=).
  std::string file_url(size_t i) const;
  // Serves until `stop()` returns true (checked about every 200 ms).
  void serve(const std::function<bool()>& stop);

 private:
  void handle(int client) const;
  std::filesystem::path root_;
  std::vector<std::filesystem::path> files_;
  int fd_ = -1, port_ = 0;
};

}  // namespace spa::cli

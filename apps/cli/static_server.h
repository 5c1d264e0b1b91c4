// spa view's HTTP server, on cpp-httplib: GET / HEAD of the files under one root folder (the
// viewer, or a report's folder) and of the files named on the command line (/files/<i>/<name>),
// and nothing else. docs/SECURITY.md says what it defends against; tests/cli/test_static_server.cpp
// and test_hostile_requests.cpp send it the attacks.
#pragma once
#include <chrono>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace spa::cli {

// The built viewer: $SPA_WEB_DIR, else web/dist of the source tree (scripts/setup.sh --web builds it).
std::filesystem::path default_web_dir();

struct ServeOptions {
  std::string host = "127.0.0.1";  // listen address; anything but loopback is the user's explicit choice
  int port = 8080;                 // 0: a free port
  size_t threads = 8;              // requests served at once
  size_t max_connections = 64;     // served + waiting; a connection beyond it gets 503 and is closed
  std::chrono::milliseconds request_deadline{10000};  // the whole request, first byte to last
  size_t max_head_bytes = 16384;   // request line + headers
  size_t max_headers = 100;        // GET and HEAD carry no body: a request with one is refused
};

// The file that URL path `path` (percent-decoded, starting with '/') names under `root`, or
// nullopt when it names none that lies inside `root` once every symlink is resolved. `root` must
// be canonical. Rejects NUL, backslashes, empty, "." and ".." segments before touching the disk.
std::optional<std::filesystem::path> confined_file(const std::filesystem::path& root, const std::string& path);

// The Content-Security-Policy of an answer: scripts and styles from this origin only, plus the
// inline <script> blocks of `html` by their SHA-256 (the viewer's import map).
std::string content_security_policy(const std::string& html);

class StaticServer {
 public:
  // Binds options.host:options.port; throws spa::Error naming the address on failure, and when
  // `root` or one of `files` does not exist.
  StaticServer(std::filesystem::path root, std::vector<std::filesystem::path> files, ServeOptions options);
  ~StaticServer();
  StaticServer(const StaticServer&) = delete;
  StaticServer& operator=(const StaticServer&) = delete;
  int port() const { return port_; }
  // The URL path of files[i] (for the viewer's ?a= / ?b=).
  std::string file_url(size_t i) const;
  // Serves until `stop()` returns true (checked about every 200 ms).
  void serve(const std::function<bool()>& stop);

 private:
  class Http;
  std::unique_ptr<Http> http_;
  std::filesystem::path root_;
  std::vector<std::filesystem::path> files_;
  int port_ = 0;
};

}  // namespace spa::cli

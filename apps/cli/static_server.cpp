#include "static_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <condition_variable>
#include <mutex>
#include <sstream>
#include <thread>

#include "spa/core/error.h"
#include "spa/core/log.h"

namespace spa::cli {
namespace {

std::string content_type(const std::filesystem::path& p) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript"}, {".mjs", "text/javascript"},
      {".css", "text/css"}, {".json", "application/json"}, {".glb", "model/gltf-binary"},
      {".png", "image/png"}, {".svg", "image/svg+xml"}};
  auto it = types.find(p.extension().string());
  return it == types.end() ? "application/octet-stream" : it->second;
}

std::string url_decode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(s[i + 1]) && std::isxdigit(s[i + 2])) {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

void send_all(int fd, const char* data, size_t n) {
  while (n > 0) {
    const ssize_t w = ::send(fd, data, n, MSG_NOSIGNAL);
    if (w <= 0) return;  // the client went away: nothing to do
    data += w;
    n -= static_cast<size_t>(w);
  }
}

// no-cache, not no-store: the browser still refetches every time (no validators are sent), but
// chromium reports a no-store body that a stream reader read to the end in more than one piece
// as aborted (net::ERR_ABORTED in the browser test; 14 of 20 such fetches, 0 of 60 with no-cache
// or arrayBuffer(): web/tests/no_store_abort_repro.mjs).
void reply(int fd, int code, const std::string& reason, const std::string& type, const std::string& body, bool head) {
  const std::string header = fmt::format(
      "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n",
      code, reason, type, body.size());
  send_all(fd, header.data(), header.size());
  if (!head) send_all(fd, body.data(), body.size());
}

// Half-close, then read until the client closes too (at most 2 s): a close() with unread bytes
// from the client sends a reset, and a reset makes the client's kernel drop the response it has
// not read yet (the large .glb is the one that loses its tail).
void close_gracefully(int fd) {
  ::shutdown(fd, SHUT_WR);
  timeval tv{2, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  char buf[4096];
  while (::recv(fd, buf, sizeof buf, 0) > 0) {
  }
  ::close(fd);
}

}  // namespace

std::filesystem::path default_web_dir() {
  if (const char* env = std::getenv("SPA_WEB_DIR")) return env;
  return std::filesystem::path(SPA_SOURCE_DIR) / "web" / "dist";
}

StaticServer::StaticServer(std::filesystem::path root, std::vector<std::filesystem::path> files, int port)
    : root_(std::move(root)), files_(std::move(files)) {
  SPA_CHECK(port >= 0 && port <= 65535, "--port {}: expected 0..65535", port);
  fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  SPA_CHECK(fd_ >= 0, "cannot open a socket: {}", std::strerror(errno));
  const int one = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd_, 16) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd_);
    SPA_THROW("cannot listen on 127.0.0.1:{}: {}", port, why);
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
}

StaticServer::~StaticServer() {
  if (fd_ >= 0) ::close(fd_);
}

std::string StaticServer::file_url(size_t i) const {
  return fmt::format("files/{}/{}", i, files_.at(i).filename().string());
}

void StaticServer::serve(const std::function<bool()>& stop) {
  // A thread per connection: browsers open speculative connections that send nothing for a
  // while, and one of those must not hold up the requests on the others.
  std::mutex m;
  std::condition_variable done;
  int active = 0;
  while (!stop()) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 200) <= 0) continue;
    const int client = ::accept(fd_, nullptr, nullptr);
    if (client < 0) continue;
    timeval tv{30, 0};  // a stalled client frees its thread after 30 s
    ::setsockopt(client, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    ::setsockopt(client, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    {
      std::lock_guard<std::mutex> lock(m);
      ++active;
    }
    std::thread([this, client, &m, &done, &active] {
      try {
        handle(client);
      } catch (const std::exception& e) {
        log::warn("spa view: {}", e.what());
      }
      close_gracefully(client);
      std::lock_guard<std::mutex> lock(m);
      --active;
      done.notify_all();
    }).detach();
  }
  // The connections still open end within their timeout; wait for them (they use this object).
  std::unique_lock<std::mutex> lock(m);
  done.wait(lock, [&] { return active == 0; });
}

void StaticServer::handle(int client) const {
  std::string request;
  char buf[4096];
  while (request.find("\r\n\r\n") == std::string::npos && request.size() < 16384) {
    const ssize_t n = ::recv(client, buf, sizeof buf, 0);
    if (n <= 0) return;
    request.append(buf, static_cast<size_t>(n));
  }
  std::istringstream line(request.substr(0, request.find("\r\n")));
  std::string method, target;
  line >> method >> target;
  const bool head = method == "HEAD";
  if (method != "GET" && !head) return reply(client, 405, "Method Not Allowed", "text/plain", "GET or HEAD only\n", false);
  const std::string path = url_decode(target.substr(0, target.find('?')));
  std::filesystem::path file;
  if (path.rfind("/files/", 0) == 0) {  // /files/<i>/<name>: the files given on the command line
    const size_t i = std::strtoul(path.c_str() + 7, nullptr, 10);
    if (i < files_.size() && path.substr(7).find('/') != std::string::npos) file = files_[i];
  } else if (path.find("..") == std::string::npos && !path.empty() && path[0] == '/') {
    file = root_ / (path == "/" ? std::string("index.html") : path.substr(1));
  }
  std::ifstream in(file, std::ios::binary);
  if (file.empty() || !std::filesystem::is_regular_file(file) || !in)
    return reply(client, 404, "Not Found", "text/plain", "not found: " + path + "\n", head);
  std::ostringstream body;
  body << in.rdbuf();
  reply(client, 200, "OK", content_type(file), body.str(), head);
}

}  // namespace spa::cli

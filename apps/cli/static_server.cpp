#include "static_server.h"

#include <httplib.h>
#include <openssl/evp.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "spa/core/error.h"
#include "spa/core/log.h"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace spa::cli {
namespace {

// Set on the accept thread while it runs a connection the pool has no room for: that connection
// is answered 503 and closed without reading it.
thread_local bool t_over_capacity = false;

std::string content_type(const fs::path& p) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript"}, {".mjs", "text/javascript"},
      {".css", "text/css"}, {".json", "application/json"}, {".glb", "model/gltf-binary"},
      {".png", "image/png"}, {".svg", "image/svg+xml"}, {".md", "text/plain; charset=utf-8"}};
  auto it = types.find(p.extension().string());
  return it == types.end() ? "application/octet-stream" : it->second;
}

// What an answer that is not a page may do: nothing (a .svg or .html opened from a 404 runs no script).
constexpr const char* kInertPolicy = "default-src 'none'; frame-ancestors 'none'";

std::string base64(const unsigned char* data, size_t n) {
  std::string out(4 * ((n + 2) / 3), '\0');
  const int len = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()), data, static_cast<int>(n));
  out.resize(static_cast<size_t>(len));
  return out;
}

std::string sha256_base64(const std::string& s) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  SPA_CHECK(EVP_Digest(s.data(), s.size(), md, &len, EVP_sha256(), nullptr) == 1, "SHA-256 failed");
  return base64(md, len);
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The connection pool: `threads` workers, and at most `capacity` connections served or waiting.
// cpp-httplib's own pool queues without bound, so a flood of idle connections would hold file
// descriptors and memory for as long as their clients like.
class BoundedPool : public httplib::TaskQueue {
 public:
  BoundedPool(size_t threads, size_t capacity) : capacity_(capacity) {
    for (size_t i = 0; i < threads; ++i) workers_.emplace_back([this] { work(); });
  }
  void enqueue(std::function<void()> fn) override {
    {
      std::lock_guard<std::mutex> lock(m_);
      if (jobs_.size() + busy_ < capacity_) {
        jobs_.push_back(std::move(fn));
        cv_.notify_one();
        return;
      }
    }
    t_over_capacity = true;  // the job answers 503 and closes at once
    fn();
    t_over_capacity = false;
  }
  void shutdown() override {
    {
      std::lock_guard<std::mutex> lock(m_);
      stopping_ = true;
    }
    cv_.notify_all();
    for (auto& t : workers_) t.join();
    workers_.clear();
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> fn;
      {
        std::unique_lock<std::mutex> lock(m_);
        cv_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
        if (jobs_.empty()) return;
        fn = std::move(jobs_.front());
        jobs_.pop_front();
        ++busy_;
      }
      fn();
      std::lock_guard<std::mutex> lock(m_);
      --busy_;
    }
  }
  size_t capacity_, busy_ = 0;
  bool stopping_ = false;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> workers_;
  std::mutex m_;
  std::condition_variable cv_;
};

// Milliseconds left until `deadline` (0 when past).
int ms_left(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left > 0 ? static_cast<int>(left) : 0;
}

bool wait_for(int fd, short events, int timeout_ms) {
  if (timeout_ms <= 0) return false;
  pollfd p{fd, events, 0};
  return ::poll(&p, 1, timeout_ms) > 0 && (p.revents & (events | POLLHUP | POLLERR));
}

// The socket as cpp-httplib's Stream, with the bytes already read (the request head) served
// first and every read bounded by the request's deadline: httplib's own socket stream times out
// each read, so a client sending a byte every few seconds would hold a worker forever.
class DeadlineStream : public httplib::Stream {
 public:
  DeadlineStream(int fd, std::string buffered, Clock::time_point deadline)
      : fd_(fd), buffered_(std::move(buffered)), deadline_(deadline) {}
  bool is_readable() const override { return at_ < buffered_.size() || wait_for(fd_, POLLIN, ms_left(deadline_)); }
  bool is_writable() const override { return wait_for(fd_, POLLOUT, kWriteTimeoutMs); }
  ssize_t read(char* ptr, size_t size) override {
    if (at_ < buffered_.size()) {
      const size_t n = std::min(size, buffered_.size() - at_);
      std::copy_n(buffered_.data() + at_, n, ptr);
      at_ += n;
      return static_cast<ssize_t>(n);
    }
    if (!is_readable()) return -1;
    return ::recv(fd_, ptr, size, 0);
  }
  ssize_t write(const char* ptr, size_t size) override {
    if (!is_writable()) return -1;
    return ::send(fd_, ptr, size, MSG_NOSIGNAL);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(::getpeername, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(::getsockname, ip, port); }
  socket_t socket() const override { return fd_; }

 private:
  static constexpr int kWriteTimeoutMs = 30000;  // a browser that stops reading a large .glb
  template <class F>
  void address(F get, std::string& ip, int& port) const {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    ip.clear();
    port = 0;
    if (get(fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0) return;
    char host[NI_MAXHOST], serv[NI_MAXSERV];
    if (::getnameinfo(reinterpret_cast<sockaddr*>(&a), len, host, sizeof host, serv, sizeof serv,
                      NI_NUMERICHOST | NI_NUMERICSERV) == 0) {
      ip = host;
      port = std::atoi(serv);
    }
  }
  int fd_;
  std::string buffered_;
  size_t at_ = 0;
  Clock::time_point deadline_;
};

enum class HeadRead { Complete, TooLarge, TooManyHeaders, TimedOut, Closed };

// Reads until the blank line that ends the request head, within the deadline and the limits.
HeadRead read_head(int fd, const ServeOptions& o, Clock::time_point deadline, std::string& head) {
  char buf[4096];
  for (;;) {
    const size_t end = std::min(head.find("\r\n\r\n"), head.find("\n\n"));
    const size_t scanned = end == std::string::npos ? head.size() : end;
    if (static_cast<size_t>(std::count(head.begin(), head.begin() + static_cast<std::ptrdiff_t>(scanned), '\n')) >
        o.max_headers)
      return HeadRead::TooManyHeaders;
    if (end != std::string::npos) return end > o.max_head_bytes ? HeadRead::TooLarge : HeadRead::Complete;
    if (head.size() > o.max_head_bytes) return HeadRead::TooLarge;
    if (!wait_for(fd, POLLIN, ms_left(deadline))) return HeadRead::TimedOut;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) return HeadRead::Closed;
    head.append(buf, static_cast<size_t>(n));
  }
}

void send_all(int fd, const std::string& s) {
  size_t at = 0;
  while (at < s.size()) {
    if (!wait_for(fd, POLLOUT, 2000)) return;
    const ssize_t w = ::send(fd, s.data() + at, s.size() - at, MSG_NOSIGNAL);
    if (w <= 0) return;
    at += static_cast<size_t>(w);
  }
}

// An answer written before httplib has parsed anything (the head was too large, too slow, or
// the server is full).
void answer_raw(int fd, int status, const char* reason) {
  const std::string body = fmt::format("{} {}\n", status, reason);
  send_all(fd, fmt::format("HTTP/1.1 {} {}\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: {}\r\n"
                           "X-Content-Type-Options: nosniff\r\nContent-Security-Policy: {}\r\nConnection: close\r\n\r\n{}",
                           status, reason, body.size(), kInertPolicy, body));
}

// Half-close, then read until the client closes too (at most 2 s): a close() with unread bytes
// from the client sends a reset, and a reset makes the client's kernel drop the response it has
// not read yet (the large .glb is the one that loses its tail).
void close_gracefully(int fd) {
  ::shutdown(fd, SHUT_WR);
  const auto until = Clock::now() + std::chrono::seconds(2);
  char buf[4096];
  while (wait_for(fd, POLLIN, ms_left(until)) && ::recv(fd, buf, sizeof buf, 0) > 0) {
  }
  ::close(fd);
}

// The reason phrases of the answers this server gives (httplib keeps its own table private).
const char* reason(int status) {
  switch (status) {
    case 400: return "Bad Request";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 408: return "Request Timeout";
    case 413: return "Payload Too Large";
    case 414: return "URI Too Long";
    case 416: return "Range Not Satisfiable";
    case 421: return "Misdirected Request";
    case 431: return "Request Header Fields Too Large";
    case 503: return "Service Unavailable";
    default: return status >= 500 ? "Server Error" : "Error";
  }
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

fs::path default_web_dir() {
  if (const char* env = std::getenv("SPA_WEB_DIR")) return env;
  return fs::path(SPA_SOURCE_DIR) / "web" / "dist";
}

std::optional<fs::path> confined_file(const fs::path& root, const std::string& path) {
  if (path.empty() || path[0] != '/') return std::nullopt;
  if (path.find('\0') != std::string::npos || path.find('\\') != std::string::npos) return std::nullopt;
  fs::path relative;
  // Segments by hand: fs::path would read a leading "//" or an absolute piece as a new root.
  for (size_t at = 1; at <= path.size();) {
    const size_t slash = std::min(path.find('/', at), path.size());
    const std::string seg = path.substr(at, slash - at);
    const bool last = slash == path.size();
    if (seg == "." || seg == ".." || (seg.empty() && !last)) return std::nullopt;
    if (!seg.empty()) relative /= seg;
    at = slash + 1;
  }
  if (relative.empty()) relative = "index.html";
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(root / relative, ec);
  if (ec) return std::nullopt;
  // Inside `root` after every symlink is resolved: `root` is a prefix of it, component by component.
  const auto [r, p] = std::mismatch(root.begin(), root.end(), resolved.begin(), resolved.end());
  if (r != root.end() || p == resolved.end()) return std::nullopt;
  if (!fs::is_regular_file(resolved, ec)) return std::nullopt;
  return resolved;
}

std::string content_security_policy(const std::string& html) {
  std::string scripts = "'self'";
  // Inline <script> blocks (no src attribute), allowed by their hash and nothing else.
  for (size_t at = 0; (at = html.find("<script", at)) != std::string::npos;) {
    const size_t open_end = html.find('>', at);
    if (open_end == std::string::npos) break;
    const size_t close = html.find("</script>", open_end);
    if (close == std::string::npos) break;
    if (html.substr(at, open_end - at).find(" src=") == std::string::npos)
      scripts += " 'sha256-" + sha256_base64(html.substr(open_end + 1, close - open_end - 1)) + "'";
    at = close;
  }
  return "default-src 'self'; script-src " + scripts +
         "; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; connect-src 'self' data: blob:; "
         "object-src 'none'; base-uri 'none'; form-action 'none'; frame-ancestors 'self'";
}

class StaticServer::Http : public httplib::Server {
 public:
  explicit Http(ServeOptions o) : opt(std::move(o)) {}
  ServeOptions opt;

 private:
  // Every connection starts here (cpp-httplib calls it on a pool worker): the head is read under
  // spa's limits, then httplib parses and answers one request on a deadline-bounded stream.
  bool process_and_close_socket(socket_t sock) override {
    if (t_over_capacity) {
      answer_raw(sock, 503, "Service Unavailable");
      ::close(sock);
      return true;
    }
    const auto deadline = Clock::now() + opt.request_deadline;
    std::string head;
    switch (read_head(sock, opt, deadline, head)) {
      case HeadRead::Complete: {
        DeadlineStream stream(sock, std::move(head), deadline);
        bool closed = false;
        process_request(stream, /*close_connection=*/true, closed, [&](httplib::Request& req) {
          stream.get_remote_ip_and_port(req.remote_addr, req.remote_port);
        });
        break;
      }
      case HeadRead::TooLarge: answer_raw(sock, 431, "Request Header Fields Too Large"); break;
      case HeadRead::TooManyHeaders: answer_raw(sock, 431, "Request Header Fields Too Large"); break;
      case HeadRead::TimedOut: answer_raw(sock, 408, "Request Timeout"); break;
      case HeadRead::Closed: break;
    }
    close_gracefully(sock);
    return true;
  }
};

StaticServer::StaticServer(fs::path root, std::vector<fs::path> files, ServeOptions options)
    : http_(std::make_unique<Http>(options)) {
  SPA_CHECK(options.port >= 0 && options.port <= 65535, "--port {}: expected 0..65535", options.port);
  std::error_code ec;
  root_ = fs::canonical(root, ec);
  SPA_CHECK(!ec && fs::is_directory(root_), "spa view: '{}' is not a folder", root.string());
  for (const auto& f : files) {
    files_.push_back(fs::canonical(f, ec));
    SPA_CHECK(!ec && fs::is_regular_file(files_.back()), "spa view: '{}' is not a file", f.string());
  }
  auto& http = *http_;
  const ServeOptions& o = http.opt;
  http.new_task_queue = [o] { return new BoundedPool(o.threads, o.max_connections); };
  http.set_payload_max_length(0);
  http.set_keep_alive_max_count(1);
  http.set_default_headers({{"X-Content-Type-Options", "nosniff"},
                            {"Cache-Control", "no-cache"},  // see the note in serve_file
                            {"Referrer-Policy", "no-referrer"}});
  http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    if (req.method != "GET" && req.method != "HEAD") {
      res.status = 405;
      res.set_header("Allow", "GET, HEAD");
      return httplib::Server::HandlerResponse::Handled;
    }
    // GET and HEAD carry no body; one announced is a smuggling attempt or a client holding the line.
    if (req.has_header("Transfer-Encoding") || (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0")) {
      res.status = 400;
      return httplib::Server::HandlerResponse::Handled;
    }
    // DNS rebinding: a page of another site whose name now resolves to this machine sends its own
    // name as Host. Only the names this server was opened under are answered.
    if (req.get_header_value_count("Host") != 1) {
      res.status = 400;
      return httplib::Server::HandlerResponse::Handled;
    }
    const std::string host = lower(req.get_header_value("Host"));
    const std::string port = ":" + std::to_string(port_);
    const std::string& listen = http_->opt.host;
    // Listening on every address (--host 0.0.0.0 or ::) is asking to be reached under any name.
    const bool wildcard = listen == "0.0.0.0" || listen == "::";
    const bool ours = host == "127.0.0.1" + port || host == "localhost" + port || host == lower(listen) + port ||
                      host == "[" + lower(listen) + "]" + port ||
                      (wildcard && host.size() > port.size() && host.compare(host.size() - port.size(), port.size(), port) == 0);
    if (!ours) {
      res.status = 421;
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // no-cache, not no-store: the browser still refetches every time (no validators are sent), but
  // chromium reports a no-store body that a stream reader read to the end in more than one piece
  // as aborted (net::ERR_ABORTED in the browser test; 14 of 20 such fetches, 0 of 60 with no-cache
  // or arrayBuffer(): web/tests/no_store_abort_repro.mjs).
  http.Get(R"(/.*)", [this](const httplib::Request& req, httplib::Response& res) {
    std::optional<fs::path> file;
    const std::string& path = req.path;
    if (path.rfind("/files/", 0) == 0) {  // /files/<i>/<name>: the files given on the command line
      for (size_t i = 0; i < files_.size(); ++i)
        if (path == "/" + file_url(i) && fs::is_regular_file(files_[i])) file = files_[i];
    } else {
      file = confined_file(root_, path);
    }
    if (!file) {
      res.status = 404;
      return;
    }
    std::string body = read_file(*file);
    const std::string type = content_type(*file);
    res.set_header("Content-Security-Policy", type.rfind("text/html", 0) == 0 ? content_security_policy(body)
                                                                            : std::string(kInertPolicy));
    res.set_content(std::move(body), type.c_str());
  });
  http.set_error_handler(httplib::Server::HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
    if (!res.has_header("Content-Security-Policy")) res.set_header("Content-Security-Policy", kInertPolicy);
    res.set_content(fmt::format("{} {}\n", res.status, reason(res.status)), "text/plain; charset=utf-8");
    return httplib::Server::HandlerResponse::Handled;
  }));
  if (options.port == 0) {
    port_ = http.bind_to_any_port(options.host);
  } else {
    port_ = http.bind_to_port(options.host, options.port) ? options.port : -1;
  }
  SPA_CHECK(port_ > 0, "cannot listen on {}:{} (in use, or not an address of this machine)", options.host,
            options.port);
}

StaticServer::~StaticServer() = default;

std::string StaticServer::file_url(size_t i) const {
  return fmt::format("files/{}/{}", i, files_.at(i).filename().string());
}

void StaticServer::serve(const std::function<bool()>& stop) {
  std::thread listening([this] { http_->listen_after_bind(); });
  while (!stop()) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  http_->stop();
  listening.join();  // the pool's workers finish their requests (each within its deadline)
}

}  // namespace spa::cli

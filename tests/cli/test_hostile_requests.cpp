// spa view's server against hostile requests, over raw sockets (no browser): paths that try to
// leave the served roots (absolute, encoded, backslashed, NUL, symlinks out of the folder),
// malformed and overlong requests, absent and foreign Host headers (DNS rebinding), other
// methods, 10,000 headers, requests that never end, and a flood of idle connections. Each one
// gets a 4xx (or a 503, or a closed connection), no answer ever carries a byte from outside the
// roots, every answer carries nosniff and a Content-Security-Policy, and the server still
// answers the legitimate request afterwards.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <thread>

#include "../../apps/cli/static_server.h"
#include "loopback_client.h"
#include "test_util.h"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kSecret = "SPA-SECRET-OUTSIDE-THE-ROOT";

// Reads until the server closes, or `limit` passes (then returns what came).
std::string read_all(int fd, std::chrono::seconds limit = std::chrono::seconds(20)) {
  std::string got;
  char buf[65536];
  const auto until = Clock::now() + limit;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
    pollfd p{fd, POLLIN, 0};
    if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    got.append(buf, static_cast<size_t>(n));
  }
  return got;
}

std::string round_trip(int port, const std::string& request) {
  const int fd = spa::test::connect_loopback(port);
  for (size_t at = 0; at < request.size();) {
    const ssize_t n = ::send(fd, request.data() + at, request.size() - at, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may close early on an oversized request: that is an answer too
    at += static_cast<size_t>(n);
  }
  std::string got = read_all(fd);
  ::close(fd);
  return got;
}

int status_of(const std::string& response) {
  if (response.rfind("HTTP/1.1 ", 0) != 0 || response.size() < 12) return 0;
  return std::atoi(response.c_str() + 9);
}

// A served root with the viewer's kind of files, a symlink out of it, and a secret beside it.
struct Served {
  spa::test::TempDir dir{"spa_hostile"};
  fs::path root = dir / "root", outside = dir / "outside";
  Served() {
    fs::create_directories(root / "sub");
    fs::create_directories(outside);
    std::ofstream(root / "index.html") << "<!doctype html><script type=\"importmap\">{}</script><p>viewer</p>";
    std::ofstream(root / "sub" / "b.js") << "export const b = 1;";
    std::ofstream(outside / "secret.txt") << kSecret;
    std::ofstream(outside / "named.glb") << "glTF-named-file";
    fs::create_symlink(outside / "secret.txt", root / "leak.txt");
    fs::create_directory_symlink(outside, root / "leakdir");
    fs::create_symlink(root / "index.html", root / "alias.html");  // a symlink that stays inside
  }
};

struct Running {
  spa::cli::StaticServer server;
  std::atomic<bool> stop{false};
  std::thread thread;
  Running(const Served& s, spa::cli::ServeOptions o)
      : server(s.root, {s.outside / "named.glb"}, o), thread([this] { server.serve([this] { return stop.load(); }); }) {}
  ~Running() {
    stop = true;
    thread.join();
  }
};

spa::cli::ServeOptions test_options() {
  spa::cli::ServeOptions o;
  o.port = 0;
  o.threads = 2;
  o.max_connections = 6;
  o.request_deadline = std::chrono::milliseconds(1500);
  return o;
}

// No answer may carry the secret or a system file, and every answer is labelled.
void expect_safe(const std::string& name, const std::string& response) {
  EXPECT_EQ(response.find(kSecret), std::string::npos) << name << ": the secret came back";
  EXPECT_EQ(response.find("root:x:0:0"), std::string::npos) << name << ": /etc/passwd came back";
  if (response.empty()) return;
  EXPECT_NE(response.find("X-Content-Type-Options: nosniff"), std::string::npos) << name << ":\n" << response;
  EXPECT_NE(response.find("Content-Security-Policy: "), std::string::npos) << name << ":\n" << response;
}

}  // namespace

TEST(HostileRequests, EveryOneIsRefusedAndNothingOutsideTheRootsComesBack) {
  Served s;
  Running r(s, test_options());
  const int port = r.server.port();
  const std::string host = fmt::format("Host: 127.0.0.1:{}\r\n", port);
  const auto get = [&](const std::string& target) { return "GET " + target + " HTTP/1.1\r\n" + host + "\r\n"; };

  struct Case {
    std::string name, request;
  };
  std::vector<Case> cases = {
      {"absolute path", get("//etc/passwd")},
      {"absolute home path", get("//root/.bashrc")},
      {"encoded slash", get("/%2fetc%2fpasswd")},
      {"two encoded slashes", get("/%2f%2fetc%2fpasswd")},
      {"encoded dot-dots", get("/..%2f..%2f..%2f..%2f..%2fetc%2fpasswd")},
      {"encoded dots", get("/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd")},
      {"plain dot-dots", get("/../../../../../etc/passwd")},
      {"dot-dots to the sibling", get("/sub/../../outside/secret.txt")},
      {"double-encoded dot-dots", get("/%252e%252e/outside/secret.txt")},
      {"overlong UTF-8 dots", get("/%c0%ae%c0%ae/outside/secret.txt")},
      {"backslashes", get("/\\..\\..\\outside\\secret.txt")},
      {"encoded backslashes", get("/%5c..%5c..%5coutside%5csecret.txt")},
      {"NUL in the path", get("/index.html%00.png")},
      {"NUL alone", get("/%00")},
      {"dot-dot-semicolon", get("/..;/outside/secret.txt")},
      {"symlink out of the root", get("/leak.txt")},
      {"symlinked folder out of the root", get("/leakdir/secret.txt")},
      {"named file with dot-dots", get("/files/0/../../outside/secret.txt")},
      {"named file out of range", get("/files/1/named.glb")},
      {"named file under another name", get("/files/0/secret.txt")},
      {"absolute-form target", get(fmt::format("http://127.0.0.1:{}/../outside/secret.txt", port))},
      {"overlong request line", get("/" + std::string(9000, 'a'))},
      {"request line over the head limit", get("/" + std::string(20000, 'a'))},
      {"garbage request line", "GARBAGE\r\n\r\n"},
      {"method alone", "GET\r\n" + host + "\r\n"},
      {"no version", "GET /index.html\r\n" + host + "\r\n"},
      {"unknown version", "GET / HTTP/9.9\r\n" + host + "\r\n"},
      {"binary request line", std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03\r\n\r\n", 17)},
      {"no Host", "GET / HTTP/1.1\r\n\r\n"},
      {"foreign Host", "GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n"},
      {"foreign Host on our port", fmt::format("GET / HTTP/1.1\r\nHost: evil.example:{}\r\n\r\n", port)},
      {"our address, another port", fmt::format("GET / HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n\r\n", port + 1)},
      {"two Hosts", "GET / HTTP/1.1\r\n" + host + "Host: evil.example\r\n\r\n"},
      {"POST", "POST / HTTP/1.1\r\n" + host + "Content-Length: 5\r\n\r\nhello"},
      {"PUT", "PUT /index.html HTTP/1.1\r\n" + host + "Content-Length: 3\r\n\r\nbad"},
      {"DELETE", "DELETE /index.html HTTP/1.1\r\n" + host + "\r\n"},
      {"OPTIONS", "OPTIONS * HTTP/1.1\r\n" + host + "\r\n"},
      {"CONNECT", "CONNECT 127.0.0.1:22 HTTP/1.1\r\n" + host + "\r\n"},
      {"10,000 headers", [&] {
         std::string req = "GET / HTTP/1.1\r\n" + host;
         for (int i = 0; i < 10000; ++i) req += fmt::format("X-H{}: {}\r\n", i, i);
         return req + "\r\n";
       }()},
      {"one 20 KiB header", "GET / HTTP/1.1\r\n" + host + "X-Big: " + std::string(20480, 'b') + "\r\n\r\n"},
      {"a body announced and never sent", "GET / HTTP/1.1\r\n" + host + "Content-Length: 100000000\r\n\r\n"},
      {"an endless chunked body", "GET / HTTP/1.1\r\n" + host + "Transfer-Encoding: chunked\r\n\r\n" + [] {
         std::string chunks;
         for (int i = 0; i < 2000; ++i) chunks += "8\r\nAAAAAAAA\r\n";
         return chunks;
       }()},
      {"a missing file", get("/missing.glb")},
      {"a folder", get("/sub")},
  };
  ASSERT_GE(cases.size(), 30u);
  for (const auto& c : cases) {
    const std::string response = round_trip(port, c.request);
    const int status = status_of(response);
    expect_safe(c.name, response);
    // A 4xx, or a closed connection without an answer; never a 2xx, 3xx or 5xx.
    EXPECT_TRUE(response.empty() || (status >= 400 && status < 500))
        << c.name << ": status " << status << "\n" << response.substr(0, 300);
  }
  // The three requests of the report, and the DNS-rebinding one, by their exact answers.
  EXPECT_EQ(status_of(round_trip(port, get("//etc/passwd"))), 404);
  EXPECT_EQ(status_of(round_trip(port, get("/%2fetc%2fpasswd"))), 404);
  EXPECT_EQ(status_of(round_trip(port, get("//root/.bashrc"))), 404);
  EXPECT_EQ(status_of(round_trip(port, "GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n")), 421);

  // What is legitimate still works, and a query string cannot steer the path.
  const std::string index = round_trip(port, get("/"));
  EXPECT_EQ(status_of(index), 200) << index;
  EXPECT_NE(index.find("<p>viewer</p>"), std::string::npos);
  EXPECT_NE(index.find("script-src 'self' 'sha256-"), std::string::npos) << index;  // the import map's hash
  expect_safe("index", index);
  EXPECT_EQ(status_of(round_trip(port, get("/?a=../../outside/secret.txt"))), 200);
  EXPECT_EQ(status_of(round_trip(port, get("/alias.html"))), 200);  // a symlink that stays inside
  EXPECT_EQ(status_of(round_trip(port, "GET / HTTP/1.1\r\nHost: localhost:" + std::to_string(port) + "\r\n\r\n")), 200);
  const std::string named = round_trip(port, get("/" + r.server.file_url(0)));
  EXPECT_EQ(status_of(named), 200);
  EXPECT_NE(named.find("glTF-named-file"), std::string::npos);
  const std::string head = round_trip(port, "HEAD /sub/b.js HTTP/1.1\r\n" + host + "\r\n");
  EXPECT_EQ(status_of(head), 200) << head;
  EXPECT_EQ(head.find("export const"), std::string::npos) << "HEAD has no body";
}

// A request that never ends (a header byte every 100 ms) is cut off at the request deadline; the
// legitimate request is answered meanwhile, and after.
TEST(HostileRequests, ARequestThatNeverEndsIsCutOff) {
  Served s;
  Running r(s, test_options());
  const int port = r.server.port();
  const std::string host = fmt::format("Host: 127.0.0.1:{}\r\n", port);
  const int slow = spa::test::connect_loopback(port);
  const std::string start = "GET / HTTP/1.1\r\n" + host + "X-Slow: ";
  ::send(slow, start.data(), start.size(), MSG_NOSIGNAL);
  bool cut_off = false;
  std::string answer;
  // Far longer than the 1.5 s deadline: a server without one keeps the connection open throughout.
  for (int i = 0; i < 200 && !cut_off; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (::send(slow, "a", 1, MSG_NOSIGNAL) != 1) cut_off = true;
    pollfd p{slow, POLLIN, 0};
    if (::poll(&p, 1, 0) > 0) {
      answer = read_all(slow, std::chrono::seconds(2));
      cut_off = true;
    }
    if (i == 3) EXPECT_EQ(status_of(round_trip(port, "GET / HTTP/1.1\r\n" + host + "\r\n")), 200);
  }
  ::close(slow);
  EXPECT_TRUE(cut_off) << "the endless request was never cut off";
  EXPECT_TRUE(answer.empty() || status_of(answer) == 408) << answer;
  EXPECT_EQ(status_of(round_trip(port, "GET / HTTP/1.1\r\n" + host + "\r\n")), 200);
}

// More idle connections than the server takes: the ones beyond its capacity are answered 503 at
// once (not queued without bound), and once the idle ones time out it serves again.
TEST(HostileRequests, AFloodOfIdleConnectionsIsBounded) {
  Served s;
  const auto o = test_options();
  Running r(s, o);
  const int port = r.server.port();
  std::vector<int> idle;
  for (size_t i = 0; i < o.max_connections + 10; ++i) idle.push_back(spa::test::connect_loopback(port));
  int refused = 0;
  for (size_t i = o.max_connections; i < idle.size(); ++i) {
    const std::string answer = read_all(idle[i], std::chrono::seconds(10));
    refused += status_of(answer) == 503;
    expect_safe("over capacity", answer);
  }
  EXPECT_GE(refused, 5) << "connections beyond the capacity must be refused, not queued";
  for (int fd : idle) ::close(fd);
  std::string ok;
  for (int attempt = 0; attempt < 50 && status_of(ok) != 200; ++attempt) {
    ok = round_trip(port, fmt::format("GET / HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n\r\n", port));
    if (status_of(ok) != 200) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  EXPECT_EQ(status_of(ok), 200) << ok;
}

TEST(HostileRequests, ConfinedFileResolvesOnlyInsideTheRoot) {
  Served s;
  const fs::path root = fs::canonical(s.root);
  EXPECT_EQ(spa::cli::confined_file(root, "/"), root / "index.html");
  EXPECT_EQ(spa::cli::confined_file(root, "/sub/b.js"), root / "sub" / "b.js");
  EXPECT_EQ(spa::cli::confined_file(root, "/alias.html"), root / "index.html");
  for (const char* p : {"", "index.html", "//etc/passwd", "/../outside/secret.txt", "/sub/../index.html",
                        "/./index.html", "/sub//b.js", "/leak.txt", "/leakdir/secret.txt", "/sub\\b.js", "/sub",
                        "/missing"})
    EXPECT_FALSE(spa::cli::confined_file(root, p).has_value()) << p;
  EXPECT_FALSE(spa::cli::confined_file(root, std::string("/index.html\0.png", 16)).has_value());
}

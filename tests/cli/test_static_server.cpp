// spa view's HTTP server (apps/cli/static_server.h) against a raw socket client: a large file
// arrives whole even when the client sends bytes the server never reads (a plain close() would
// answer those with a reset and the client would lose the response's tail), HEAD has no body,
// missing files and paths out of the folder are 404. The attacks: test_hostile_requests.cpp.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <random>
#include <thread>

#include "../../apps/cli/static_server.h"
#include "loopback_client.h"
#include "test_util.h"

namespace {

// Sends `request`, then `late` after 100 ms, then reads everything until the server closes.
std::string fetch(int port, const std::string& request, const std::string& late = "") {
  const int fd = spa::test::connect_loopback(port);
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  if (!late.empty()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ::send(fd, late.data(), late.size(), MSG_NOSIGNAL);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the server is done sending by now
  }
  std::string got;
  char buf[65536];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) got.append(buf, static_cast<size_t>(n));
  ::close(fd);
  return got;
}

std::string body_of(const std::string& response) {
  const size_t at = response.find("\r\n\r\n");
  return at == std::string::npos ? "" : response.substr(at + 4);
}

}  // namespace

TEST(StaticServer, LargeFileArrivesWholeHeadHasNoBodyAndOutsidePathsAre404) {
  spa::test::TempDir dir;
  std::string big(3 << 20, '\0');
  std::mt19937 rng(7);
  for (auto& c : big) c = static_cast<char>(rng());
  std::ofstream(dir / "big.glb", std::ios::binary).write(big.data(), static_cast<std::streamsize>(big.size()));
  std::ofstream(dir / "index.html") << "<p>hi</p>";
  spa::cli::ServeOptions options;
  options.port = 0;
  spa::cli::StaticServer server(dir.path(), {dir / "big.glb"}, options);
  const std::string host = fmt::format("Host: 127.0.0.1:{}\r\n", server.port());
  std::atomic<bool> stop{false};
  std::thread serving([&] { server.serve([&] { return stop.load(); }); });

  const std::string get = "GET /big.glb HTTP/1.1\r\n" + host + "\r\n";
  const std::string plain = fetch(server.port(), get);
  EXPECT_NE(plain.find("Content-Length: " + std::to_string(big.size())), std::string::npos) << plain.substr(0, 200);
  EXPECT_NE(plain.find("Content-Type: model/gltf-binary"), std::string::npos);
  EXPECT_TRUE(body_of(plain) == big) << body_of(plain).size() << " of " << big.size() << " bytes";
  const std::string with_late_bytes = fetch(server.port(), get, "EXTRA BYTES THE SERVER NEVER READS");
  EXPECT_TRUE(body_of(with_late_bytes) == big) << body_of(with_late_bytes).size() << " of " << big.size() << " bytes";
  EXPECT_TRUE(body_of(fetch(server.port(), "GET /" + server.file_url(0) + " HTTP/1.1\r\n" + host + "\r\n")) == big);

  const std::string head = fetch(server.port(), "HEAD /big.glb HTTP/1.1\r\n" + host + "\r\n");
  EXPECT_EQ(head.rfind("HTTP/1.1 200 OK", 0), 0u) << head;
  EXPECT_EQ(body_of(head), "");
  EXPECT_EQ(body_of(fetch(server.port(), "GET / HTTP/1.1\r\n" + host + "\r\n")), "<p>hi</p>");
  for (const char* path : {"/missing.glb", "/../etc/passwd", "/files/1/big.glb", "/files/0"})
    EXPECT_EQ(fetch(server.port(), fmt::format("GET {} HTTP/1.1\r\n{}\r\n", path, host)).rfind("HTTP/1.1 404", 0), 0u) << path;
  EXPECT_EQ(fetch(server.port(), "POST / HTTP/1.1\r\n" + host + "\r\n").rfind("HTTP/1.1 405", 0), 0u);
  stop = true;
  serving.join();
}

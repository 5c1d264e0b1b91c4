// The raw-socket client of the server tests (test_static_server.cpp, test_hostile_requests.cpp):
// no HTTP library, so that a test can send what no library would.
#pragma once
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace spa::test {

// A TCP connection to 127.0.0.1:port (a test failure when refused).
inline int connect_loopback(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0) << "127.0.0.1:" << port;
  return fd;
}

}  // namespace spa::test

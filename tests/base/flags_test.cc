// The flag parser's value checks (base/flags.h).
#include "base/flags.h"

#include <gtest/gtest.h>

namespace mmrl {
namespace {

TEST(CheckHostPortTest, AcceptsHostsAndPortsInRange) {
  for (const char* ok : {"127.0.0.1:0", "127.0.0.1:65535", "localhost:7070", "0.0.0.0:1",
                         "[::1]:7070", "node-3.cluster:80"}) {
    EXPECT_TRUE(CheckHostPort("listen", ok).ok()) << ok;
  }
}

TEST(CheckHostPortTest, RefusesPortsOutOfRangeAndMalformedAddresses) {
  // 70000 would otherwise be served on 70000 mod 65536 = 4464.
  for (const char* bad :
       {"127.0.0.1:70000", "127.0.0.1:65536", "127.0.0.1:-1", "127.0.0.1:", "127.0.0.1:80x",
        "127.0.0.1:0x10", "127.0.0.1: 80", "127.0.0.1", ":7070", "[]:7070", "::1:7070", "[::1:7070",
        "a b:1", "", "127.0.0.1:0000070000"}) {
    absl::Status s = CheckHostPort("listen", bad);
    EXPECT_TRUE(absl::IsInvalidArgument(s)) << bad;
    EXPECT_NE(std::string(s.message()).find("--listen"), std::string::npos) << s;
  }
}

}  // namespace
}  // namespace mmrl

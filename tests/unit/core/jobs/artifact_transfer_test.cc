#include "wla3/jobs/artifact_transfer.h"

#include <gtest/gtest.h>

#include <random>

namespace wla3::jobs {
namespace {

TEST(Base64, EncodesTheRfc4648VectorsAndDecodesThemBack) {
  // RFC 4648 §10.
  const std::pair<const char*, const char*> vectors[] = {{"", ""},
                                                         {"f", "Zg=="},
                                                         {"fo", "Zm8="},
                                                         {"foo", "Zm9v"},
                                                         {"foob", "Zm9vYg=="},
                                                         {"fooba", "Zm9vYmE="},
                                                         {"foobar", "Zm9vYmFy"}};
  for (const auto& [plain, coded] : vectors) {
    EXPECT_EQ(Base64Encode(plain), coded);
    auto back = Base64Decode(coded);
    ASSERT_TRUE(back.ok()) << coded;
    EXPECT_EQ(*back, plain);
  }
}

TEST(Base64, RoundTripsEveryByteValue) {
  std::mt19937 rng(7);
  for (size_t n : {1u, 2u, 3u, 255u, 256u, 4097u}) {
    std::string bytes(n, '\0');
    for (char& c : bytes) c = static_cast<char>(rng() & 0xff);
    auto back = Base64Decode(Base64Encode(bytes));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, bytes) << n;
  }
}

TEST(Base64, RefusesMalformedTextAndSaysWhere) {
  for (const char* bad : {"Zm9", "Zm9v!A==", "Zg=a", "=Zm9", "Zm==Zm9v"}) {
    auto r = Base64Decode(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), Code::kCorruption) << bad;
    EXPECT_NE(r.status().message().find("base64"), std::string::npos);
  }
}

}  // namespace
}  // namespace wla3::jobs

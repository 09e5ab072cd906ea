#include "wla3/common/hash.h"

#include <gtest/gtest.h>

#include <vector>

namespace wla3 {
namespace {

TEST(Sha256, MatchesFipsVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, IncrementalEqualsOneShot) {
  std::string data(1000, 'x');
  for (size_t i = 0; i < data.size(); ++i) data[i] = char(i * 31);
  Sha256 s;
  for (size_t i = 0; i < data.size(); i += 37)
    s.Update(data.data() + i, std::min<size_t>(37, data.size() - i));
  EXPECT_EQ(s.FinishHex(), Sha256Hex(data));
}

TEST(Hash64, StableAndSensitiveToEveryByte) {
  std::vector<uint8_t> buf(257);
  for (size_t i = 0; i < buf.size(); ++i) buf[i] = uint8_t(i);
  const uint64_t base = Hash64(buf.data(), buf.size());
  EXPECT_EQ(base, Hash64(buf.data(), buf.size()));
  for (size_t i = 0; i < buf.size(); ++i) {
    buf[i] ^= 1;
    EXPECT_NE(Hash64(buf.data(), buf.size()), base) << "byte " << i;
    buf[i] ^= 1;
  }
  EXPECT_NE(Hash64(buf.data(), buf.size(), 1), base);
  EXPECT_EQ(Hex64(0x1234abcdULL), "000000001234abcd");
}

}  // namespace
}  // namespace wla3

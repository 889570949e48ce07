#include "pathformer/planning/eval_corpus.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>
#include <string>
#include <vector>

namespace pathformer {
namespace {

std::string Npy(const std::string& descr, const std::string& shape, const std::string& data) {
  std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  return out + header + data;
}

void Put(std::string* s, std::uint64_t v, int n) {
  for (int i = 0; i < n; ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

// A zip archive with deflated members, as zipfile.ZIP_DEFLATED writes them.
std::string Zip(const std::vector<std::pair<std::string, std::string>>& members) {
  std::string out, central;
  for (const auto& [name, data] : members) {
    z_stream s{};
    deflateInit2(&s, 6, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
    std::string comp(deflateBound(&s, data.size()), '\0');
    s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
    s.avail_in = data.size();
    s.next_out = reinterpret_cast<Bytef*>(&comp[0]);
    s.avail_out = comp.size();
    EXPECT_EQ(deflate(&s, Z_FINISH), Z_STREAM_END);
    comp.resize(s.total_out);
    deflateEnd(&s);
    const std::uint32_t crc = crc32(0, reinterpret_cast<const Bytef*>(data.data()), data.size());
    const std::size_t offset = out.size();
    Put(&out, 0x04034b50, 4); Put(&out, 20, 2); Put(&out, 0, 2); Put(&out, 8, 2);
    Put(&out, 0, 4); Put(&out, crc, 4); Put(&out, comp.size(), 4); Put(&out, data.size(), 4);
    Put(&out, name.size(), 2); Put(&out, 0, 2);
    out += name + comp;
    Put(&central, 0x02014b50, 4); Put(&central, 20, 2); Put(&central, 20, 2); Put(&central, 0, 2);
    Put(&central, 8, 2); Put(&central, 0, 4); Put(&central, crc, 4); Put(&central, comp.size(), 4);
    Put(&central, data.size(), 4); Put(&central, name.size(), 2); Put(&central, 0, 2);
    Put(&central, 0, 2); Put(&central, 0, 2); Put(&central, 0, 2); Put(&central, 0, 4);
    Put(&central, offset, 4);
    central += name;
  }
  const std::size_t cd_off = out.size();
  out += central;
  Put(&out, 0x06054b50, 4); Put(&out, 0, 2); Put(&out, 0, 2); Put(&out, members.size(), 2);
  Put(&out, members.size(), 2); Put(&out, central.size(), 4); Put(&out, cd_off, 4); Put(&out, 0, 2);
  return out;
}

std::string WriteTemp(const std::string& name, const std::string& bytes) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

TEST(EvalCorpus, ParsesNpyHeader) {
  const std::string data = std::string("\x01\x00\x01\x01\x00\x00", 6);
  const std::string npy = Npy("|b1", "(2, 3)", data);
  NpyBytes a;
  Status s = ParseNpy(std::vector<std::uint8_t>(npy.begin(), npy.end()), &a);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(a.shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(a.data, (std::vector<std::uint8_t>{1, 0, 1, 1, 0, 0}));
  const std::string npy1 = Npy("|u1", "(4,)", "abcd");
  ASSERT_TRUE(ParseNpy(std::vector<std::uint8_t>(npy1.begin(), npy1.end()), &a).ok());
  EXPECT_EQ(a.shape, (std::vector<std::int64_t>{4}));
  for (const std::string& bad : {Npy("<f4", "(1,)", "abcd"), Npy("|b1", "(3,)", "ab"),
                                 std::string("not numpy at all")}) {
    EXPECT_EQ(ParseNpy(std::vector<std::uint8_t>(bad.begin(), bad.end()), &a).code(),
              StatusCode::kInvalidArgument);
  }
}

TEST(EvalCorpus, ReadsDeflatedNpzMembers) {
  std::string big(45 * 45 * 35 * 2, '\0');
  for (std::size_t i = 0; i < big.size(); i += 7) big[i] = 1;
  const std::string path = WriteTemp("scenes.npz", Zip({{"occupied.npy", Npy("|b1", "(1, 2)", "\x01\x01")},
                                                         {"free.npy", Npy("|b1", "(2, 45, 45, 35)", big)}}));
  NpyBytes a;
  Status s = ReadNpzMember(path, "free.npy", &a);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(a.shape, (std::vector<std::int64_t>{2, 45, 45, 35}));
  EXPECT_EQ(std::string(a.data.begin(), a.data.end()), big);
  EXPECT_EQ(ReadNpzMember(path, "nothing.npy", &a).code(), StatusCode::kNotFound);
  EXPECT_EQ(ReadNpzMember("/nonexistent.npz", "free.npy", &a).code(), StatusCode::kNotFound);
  // a corrupted byte inside the compressed data is caught (inflate error or CRC)
  std::string zip = Zip({{"free.npy", Npy("|b1", "(2, 45, 45, 35)", big)}});
  zip[200] ^= 0x5a;
  EXPECT_EQ(ReadNpzMember(WriteTemp("bad.npz", zip), "free.npy", &a).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadNpzMember(WriteTemp("trunc.npz", zip.substr(0, 100)), "free.npy", &a).code(),
            StatusCode::kInvalidArgument);
}

TEST(EvalCorpus, LoadErrors) {
  EvalCorpus c;
  EXPECT_EQ(LoadEvalCorpus("/nonexistent_corpus", "val", &c).code(), StatusCode::kNotFound);
  EXPECT_EQ(LoadEvalCorpus("/tmp", "test", &c).code(), StatusCode::kInvalidArgument);
  const std::string dir = ::testing::TempDir() + "/not_a_corpus";
  std::system(("mkdir -p " + dir).c_str());
  std::ofstream(dir + "/manifest.json") << "{\"format\": \"something-else\"}";
  Status s = LoadEvalCorpus(dir, "all", &c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
}

}  // namespace
}  // namespace pathformer

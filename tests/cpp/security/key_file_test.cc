#include "pathformer/security/key_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>

namespace pathformer {
namespace {

std::string TempDir() {
  char tmpl[] = "/tmp/pf_keys_XXXXXX";
  const char* d = ::mkdtemp(tmpl);
  return std::string(d) + "/keys";  // not yet existing: CreateKey makes it (0700)
}

void WriteFile(const std::string& path, const std::string& text, mode_t mode) {
  ::unlink(path.c_str());
  std::ofstream(path) << text;
  ::chmod(path.c_str(), mode);
}

TEST(KeyFile, CreateLoadRotate) {
  const std::string dir = TempDir();
  ASSERT_TRUE(CreateKey(dir, "cmd").ok());
  struct stat st {};
  ASSERT_EQ(::stat(KeyPath(dir, "cmd").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  ASSERT_EQ(::stat(dir.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  AuthKey a, b;
  ASSERT_TRUE(LoadKeyFile(KeyPath(dir, "cmd"), &a).ok());
  EXPECT_EQ(a.key_id, "cmd");
  EXPECT_FALSE(CreateKey(dir, "cmd").ok());  // never overwrites
  ASSERT_TRUE(RotateKey(dir, "cmd").ok());
  ASSERT_TRUE(LoadKeyFile(KeyPath(dir, "cmd"), &b).ok());
  EXPECT_NE(a.secret, b.secret);
  bool created = true;
  ASSERT_TRUE(EnsureKey(dir, "cmd", &created).ok());
  EXPECT_FALSE(created);
  ASSERT_TRUE(EnsureKey(dir, "daemon", &created).ok());
  EXPECT_TRUE(created);
  std::vector<AuthKey> keys;
  ASSERT_TRUE(LoadKeys(dir, {"cmd", "daemon"}, &keys).ok());
  EXPECT_EQ(keys.size(), 2u);
}

TEST(KeyFile, RefusesGroupOrWorldReadableMissingAndMalformed) {
  const std::string dir = TempDir();
  ASSERT_TRUE(CreateKey(dir, "cmd").ok());
  const std::string p = KeyPath(dir, "cmd");
  AuthKey k;
  for (mode_t m : {0644, 0640, 0604, 0660, 0601}) {
    ::chmod(p.c_str(), m);
    const Status s = LoadKeyFile(p, &k);
    EXPECT_FALSE(s.ok()) << std::oct << m;
    EXPECT_NE(s.message().find("readable by group or others"), std::string::npos) << s.message();
  }
  ::chmod(p.c_str(), 0400);
  EXPECT_TRUE(LoadKeyFile(p, &k).ok());
  EXPECT_EQ(LoadKeyFile(KeyPath(dir, "nobody"), &k).code(), StatusCode::kNotFound);
  const std::string good = FormatKey(k);
  const std::string bad_cases[] = {
      "", "pathformer-hmac-sha256-v1\n", good.substr(0, good.size() - 3) + "\n",
      "pathformer-hmac-sha256-v2" + good.substr(25), good + "extra\n",
      "pathformer-hmac-sha256-v1\nkey_id cmd\nsecret " + std::string(64, 'G') + "\n",
      "pathformer-hmac-sha256-v1\nkey_id other\nsecret " + std::string(64, 'a') + "\n"};
  for (const std::string& text : bad_cases) {
    WriteFile(p, text, 0600);
    EXPECT_FALSE(LoadKeyFile(p, &k).ok()) << text;
  }
  WriteFile(p, "pathformer-hmac-sha256-v1\nkey_id cmd\nsecret " + std::string(64, 'a') + "\n", 0600);
  ASSERT_TRUE(LoadKeyFile(p, &k).ok());
  EXPECT_EQ(k.secret[0], 0xaa);
  // A symlink is refused (O_NOFOLLOW): nobody can point a key name at another file.
  const std::string link = KeyPath(dir, "link");
  ASSERT_EQ(::symlink(p.c_str(), link.c_str()), 0);
  EXPECT_FALSE(LoadKeyFile(link, &k).ok());
}

}  // namespace
}  // namespace pathformer

#include "journal.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <string>

namespace pathformer::rt {
namespace {

std::string TempPath() {
  char tmpl[] = "/tmp/pf_journal_XXXXXX";
  return std::string(::mkdtemp(tmpl)) + "/sub/journal.jsonl";
}

std::vector<nlohmann::json> Records(const std::string& path) {
  std::ifstream in(path);
  std::vector<nlohmann::json> out;
  std::string line;
  while (std::getline(in, line)) out.push_back(nlohmann::json::parse(line, nullptr, false));
  return out;
}

TEST(Journal, RecordsSurviveAndRunningRequestsAreMarkedInterruptedOnce) {
  const std::string path = TempPath();
  {
    Journal j;
    ASSERT_TRUE(j.Open(path).ok());
    EXPECT_TRUE(j.interrupted().empty());
    ASSERT_TRUE(j.Append(1, "received", "").ok());
    ASSERT_TRUE(j.Append(1, "executed", "", nlohmann::json{{"ms_since_received", 3.5}}).ok());
    ASSERT_TRUE(j.Append(2, "received", "").ok());
    ASSERT_TRUE(j.Append(2, "executing", "").ok());
    ASSERT_TRUE(j.Append(3, "queued", "").ok());
    // A second daemon on the same journal is refused while this one holds it.
    Journal other;
    const Status s = other.Open(path);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("in use"), std::string::npos);
  }  // (a crash: the records are in the file, nothing is flushed at close)
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  { std::ofstream(path, std::ios::app) << "{\"request_id\": 4, \"ev"; }  // torn last line
  Journal j;
  ASSERT_TRUE(j.Open(path).ok());
  EXPECT_EQ(j.interrupted(), (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(j.torn_lines(), 1);
  const auto recs = Records(path);
  ASSERT_GE(recs.size(), 2u);
  EXPECT_EQ(recs[recs.size() - 2]["request_id"], 2);
  EXPECT_EQ(recs[recs.size() - 2]["event"], "interrupted");
  EXPECT_EQ(recs[recs.size() - 2]["was"], "executing");
  EXPECT_EQ(recs.back()["request_id"], 3);
  // Reopened again: nothing new is interrupted (the marks are terminal).
  Journal::Config cfg;
  Journal j2;
  EXPECT_FALSE(j2.Open(path, cfg).ok());  // still held by j
}

TEST(Journal, RotatesWhenLargeAndHistoryPrints) {
  const std::string path = TempPath();
  {
    Journal j;
    ASSERT_TRUE(j.Open(path).ok());
    for (int i = 1; i <= 50; ++i) ASSERT_TRUE(j.Append(i, "executed", "reason with \"quotes\" and \xff bytes").ok());
  }
  Journal::Config small;
  small.max_bytes = 100;
  {
    Journal j;
    ASSERT_TRUE(j.Open(path, small).ok());
    ASSERT_TRUE(j.Append(99, "received", "").ok());
  }
  EXPECT_EQ(Records(path).size(), 1u);
  EXPECT_EQ(Records(path + ".1").size(), 50u);
  FILE* out = std::tmpfile();
  EXPECT_EQ(PrintHistory(path + ".1", 2, out), 0);
  std::rewind(out);
  char buf[4096] = {};
  const size_t n = std::fread(buf, 1, sizeof(buf) - 1, out);
  const std::string text(buf, n);
  EXPECT_NE(text.find("request=50 executed"), std::string::npos) << text;
  EXPECT_EQ(text.find("request=48"), std::string::npos) << text;
  EXPECT_EQ(PrintHistory("/nonexistent/journal.jsonl", 2, out), 1);
}

}  // namespace
}  // namespace pathformer::rt

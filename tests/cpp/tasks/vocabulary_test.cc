#include "pathformer/tasks/vocabulary.h"

#include <cstdio>
#include <memory>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "pathformer/tasks/scene_labels.h"

namespace pathformer {
namespace {

TEST(Vocabulary, SynonymsMapOntoSceneLabels) {
  std::set<std::string> labels = {"table"};
  for (const SceneLabel& l : kSceneLabels) labels.insert(l.label);
  for (const Synonym& s : Synonyms()) EXPECT_TRUE(labels.count(s.label)) << s.phrase << " -> " << s.label;
  size_t n = 0;
  EXPECT_EQ(MatchNoun(Tokenize("cereal box please"), 0, false, &n), "cereal");
  EXPECT_EQ(n, 2u);
  EXPECT_EQ(MatchNoun(Tokenize("box"), 0, false, &n), "box");
  EXPECT_EQ(MatchNoun(Tokenize("box"), 0, true, &n), "container");
  EXPECT_EQ(MatchNoun(Tokenize("banana"), 0, false, &n), "");
}

// The generated table equals the Python scene generator's classes (its one source of truth).
TEST(Vocabulary, SceneLabelsMatchThePythonCatalogue) {
  const std::string py = PATHFORMER_PYTHON;
  if (py.empty()) GTEST_SKIP() << "no PATHFORMER_PYTHON";
  const std::string cmd = "cd " + std::string(PATHFORMER_SOURCE_DIR) + "/python_train && " + py +
                          " -c \"from pathformer.scenes import CATALOGUE, GRASPABLE, TALL; "
                          "print(' '.join(f'{k}:{v[0]}:{int(k in GRASPABLE)}:{int(k in TALL)}' for k, v in CATALOGUE.items()))\"";
  std::unique_ptr<FILE, int (*)(FILE*)> p(popen(cmd.c_str(), "r"), pclose);
  ASSERT_TRUE(p);
  char buf[4096] = {0};
  ASSERT_TRUE(std::fgets(buf, sizeof(buf), p.get()));
  std::string want = buf;
  while (!want.empty() && (want.back() == '\n' || want.back() == '\r')) want.pop_back();
  // Order-free: CMake's JSON reader lists members sorted, Python in file order.
  std::set<std::string> want_set, got_set;
  for (size_t i = 0, j; i < want.size(); i = j + 1) {
    j = want.find(' ', i);
    if (j == std::string::npos) j = want.size();
    want_set.insert(want.substr(i, j - i));
  }
  for (const SceneLabel& l : kSceneLabels)
    got_set.insert(std::string(l.label) + ":" + l.shape + ":" + (l.graspable ? "1" : "0") + ":" + (l.tall ? "1" : "0"));
  EXPECT_EQ(got_set, want_set);
}

// Every colour the scenes paint objects with is a colour word of the vocabulary.
TEST(Vocabulary, SceneColoursAreUnderstood) {
  for (const char* c : kSceneColours) EXPECT_EQ(CanonicalColour(c), c);
}

TEST(Vocabulary, TokensNumbersUnitsColours) {
  EXPECT_EQ(Tokenize("Reach x=200mm, (0.5)."), (std::vector<std::string>{"reach", "x", "200", "mm", ",", "0.5", "."}));
  double v = 0;
  EXPECT_TRUE(ParseDecimal("-0.23", &v));
  EXPECT_DOUBLE_EQ(v, -0.23);
  EXPECT_TRUE(ParseDecimal("1e3", &v));
  for (const char* bad : {"nan", "inf", "0x10", "1e999", "1.2.3", "-", "", "e5", "5e"}) EXPECT_FALSE(ParseDecimal(bad, &v)) << bad;
  EXPECT_DOUBLE_EQ(UnitToMetres("centimetres"), 0.01);
  EXPECT_EQ(UnitToMetres("parsec"), 0.0);
  EXPECT_EQ(CanonicalColour("gray"), "grey");
  EXPECT_EQ(CanonicalColour("shiny"), "");
  EXPECT_EQ(SizeOf("biggest"), SizeWord::kLarge);
  EXPECT_EQ(OrdinalOf("3rd"), 3);
  EXPECT_EQ(OrdinalOf("last"), -1);
}

}  // namespace
}  // namespace pathformer

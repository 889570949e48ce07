#include "pathformer/tasks/instruction.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "phrasings.h"

namespace pathformer {
namespace {

TEST(Instruction, ParsesThePapersForms) {
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("pickup smartphone > place in container", &ins).ok());
  EXPECT_EQ(ins.task_type(), "pick_place");
  EXPECT_EQ(ins.steps[0].object, "smartphone");
  EXPECT_EQ(ins.steps[1].destination, "container");
  ASSERT_TRUE(ParseInstruction("reach 200 -230 5", &ins).ok());
  EXPECT_EQ(ins.task_type(), "reach");
  EXPECT_DOUBLE_EQ(ins.steps[0].target_m[0], 0.2);
  EXPECT_DOUBLE_EQ(ins.steps[0].target_m[1], -0.23);
  EXPECT_DOUBLE_EQ(ins.steps[0].target_m[2], 0.005);
  ASSERT_TRUE(ParseInstruction("Pick up the phone > put it in the bin", &ins).ok());
  EXPECT_EQ(ins.steps[0].object, "smartphone");
  EXPECT_EQ(ins.steps[1].destination, "container");
  ASSERT_TRUE(ParseInstruction("pickup an object", &ins).ok());
  EXPECT_EQ(ins.steps[0].object, "");
  ASSERT_TRUE(ParseInstruction("place on table", &ins).ok());
  EXPECT_EQ(ins.task_type(), "place");
}

TEST(Instruction, RejectsWhatItDoesNotUnderstand) {
  Instruction ins;
  Status s = ParseInstruction("dance", &ins);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("unknown action"), std::string::npos);
  EXPECT_FALSE(ParseInstruction("reach 1 2", &ins).ok());
  EXPECT_FALSE(ParseInstruction("reach 1 2 nan", &ins).ok());
  EXPECT_FALSE(ParseInstruction("pickup", &ins).ok());
  EXPECT_FALSE(ParseInstruction("pickup cup >", &ins).ok());
  EXPECT_FALSE(ParseInstruction("place", &ins).ok());
  EXPECT_FALSE(ParseInstruction("place cup > pickup cup", &ins).ok());  // not a task graph we run
  EXPECT_FALSE(ParseInstruction(std::string(600, 'a'), &ins).ok());
  EXPECT_FALSE(ParseInstruction("", &ins).ok());
}

TEST(Instruction, KeepsTheQualifiersAndTheUnits) {
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("pick up the second red mug from the left and put it next to the kettle", &ins).ok());
  ASSERT_EQ(ins.steps.size(), 2u);
  EXPECT_EQ(ins.steps[0].object, "cup");
  EXPECT_EQ(ins.steps[0].what.colour, "red");
  EXPECT_EQ(ins.steps[0].what.ordinal, 2);
  EXPECT_EQ(ins.steps[0].what.side, Side::kLeft);
  EXPECT_EQ(ins.steps[1].relation, PlaceRelation::kNextTo);
  EXPECT_EQ(ins.steps[1].destination, "table");  // a table spot, beside `where`
  EXPECT_EQ(ins.steps[1].where.label, "kettle");
  ASSERT_TRUE(ParseInstruction("move to 0.2 -0.23 0.005 m", &ins).ok());
  EXPECT_NEAR(ins.steps[0].target_m[1], -0.23, 1e-12);
  EXPECT_FALSE(ins.steps[0].relative);
  ASSERT_TRUE(ParseInstruction("move 2 cm up", &ins).ok());
  EXPECT_TRUE(ins.steps[0].relative);
  EXPECT_NEAR(ins.steps[0].target_m[2], 0.02, 1e-12);
  // "box" is the container after in / into / to, the class box otherwise.
  ASSERT_TRUE(ParseInstruction("put the book on the box", &ins).ok());
  EXPECT_EQ(ins.steps[1].destination, "box");
  ASSERT_TRUE(ParseInstruction("put the book in the box", &ins).ok());
  EXPECT_EQ(ins.steps[1].destination, "container");
  ASSERT_TRUE(ParseInstruction("pick up the box", &ins).ok());
  EXPECT_EQ(ins.steps[0].object, "box");
  EXPECT_EQ(CanonicalLabel("Mobile Phone"), "smartphone");
  EXPECT_EQ(CanonicalLabel("box"), "box");
}

// The phrasing table drives the parser: every "tune" row must parse as written; the held-out rows
// (written before the parser, never used to change it) are scored on their own and must stay
// above a floor so that a regression shows.
TEST(Instruction, PhrasingTable) {
  const std::vector<PhrasingRow> rows = ReadPhrasings(std::string(PATHFORMER_TEST_DATA) + "/phrasings.tsv");
  int n[2] = {0, 0}, ok[2] = {0, 0};
  for (const PhrasingRow& row : rows) {
    std::string got;
    const bool pass = RowPasses(row, &got);
    const int k = row.split == "heldout" ? 1 : 0;
    ASSERT_TRUE(row.split == "tune" || row.split == "heldout") << "line " << row.line;
    ++n[k];
    ok[k] += pass;
    if (k == 0) {
      EXPECT_TRUE(pass) << "line " << row.line << ": '" << row.text << "'\n  want " << row.expected << "\n  got  " << got;
    } else if (!pass) {
      std::printf("held-out miss, line %d: '%s'\n  want %s\n  got  %s\n", row.line, row.text.c_str(),
                  row.expected.c_str(), got.c_str());
    }
  }
  std::printf("phrasings: tune %d/%d, held-out %d/%d (%.1f %%)\n", ok[0], n[0], ok[1], n[1],
              n[1] ? 100.0 * ok[1] / n[1] : 0.0);
  EXPECT_GE(n[0] + n[1], 150);
  EXPECT_GE(n[1], 40);
  EXPECT_GE(ok[1], n[1] * 9 / 10);
}

// A tilted reach (calibration views): degrees about the base x, then y axis; at most 45 deg;
// relative moves and other tasks take no tilt.
TEST(Instruction, ATiltedReach) {
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("reach 300 0 250 tilt 20 -10", &ins).ok());
  ASSERT_EQ(ins.steps.size(), 1u);
  EXPECT_DOUBLE_EQ(ins.steps[0].target_m[0], 0.3);
  EXPECT_NEAR(ins.steps[0].tool_tilt_rad[0], 20 * M_PI / 180, 1e-12);
  EXPECT_NEAR(ins.steps[0].tool_tilt_rad[1], -10 * M_PI / 180, 1e-12);
  EXPECT_EQ(DescribeInstruction(ins), "reach(300,0,250 tilt 20.0,-10.0)");
  ASSERT_TRUE(ParseInstruction("reach 300 0 250", &ins).ok());
  EXPECT_EQ(ins.steps[0].tool_tilt_rad[0], 0.0);
  EXPECT_EQ(DescribeInstruction(ins), "reach(300,0,250)");
  for (const char* bad : {"reach 300 0 250 tilt 50 0", "reach 300 0 250 tilt 20", "reach 300 0 250 tilt x y",
                          "reach 300 0 250 tilt 10 10 10", "move up 20 mm tilt 10 10", "pick the cup tilt 10 10"}) {
    Status s = ParseInstruction(bad, &ins);
    EXPECT_FALSE(s.ok()) << bad;
  }
  Status s = ParseInstruction("reach 300 0 250 tilt 50 0", &ins);
  EXPECT_NE(s.message().find("45 deg"), std::string::npos) << s.message();
}

// Nothing a user can type crashes the parser or leaves a half-filled instruction.
TEST(Instruction, RefusesGarbageCleanly) {
  const char* cases[] = {">>>", "pick > > place", "reach - - -", "reach 1e400 0 0", "reach x y z", "pick the the the",
                         "put it it", "move by", "pick up the cup nearest the cup nearest the can", "\x01\xff",
                         "reach 1 2 3 4", "place at 1 2", "pick 2nd", ", , ,", "and then", "put . in"};
  for (const char* c : cases) {
    Instruction ins;
    ins.text = "unchanged";
    Status s = ParseInstruction(c, &ins);
    if (!s.ok()) EXPECT_EQ(ins.text, "unchanged") << c;
  }
}

}  // namespace
}  // namespace pathformer

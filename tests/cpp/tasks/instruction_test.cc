#include "pathformer/tasks/instruction.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace pathformer

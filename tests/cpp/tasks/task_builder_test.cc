#include "pathformer/tasks/task_builder.h"

#include <gtest/gtest.h>

namespace pathformer {
namespace {

LatticeSpec Spec() {
  LatticeSpec s;
  s.resolution_m = 0.02;
  s.x_min = -22; s.x_max = 22; s.y_min = -22; s.y_max = 22; s.z_min = 0; s.z_max = 34;
  return s;
}

class TaskBuilderTest : public ::testing::Test {
 protected:
  TaskBuilderTest() : spec_(Spec()), builder_(spec_, TaskBuilderConfig()), free_(spec_.num_cells(), 1) {}
  LatticeSpec spec_;
  TaskBuilder builder_;
  std::vector<uint8_t> free_;
};

TEST_F(TaskBuilderTest, PickPlaceWaypointsFollowTheCorpusRules) {
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("pickup cup > place in container", &ins).ok());
  // a 100 mm cup at (0.2, -0.2): top cell 5 (spans 90-110 mm), grasp cell z = 6
  std::vector<Detection> dets = {{"cup", {0.2, -0.2, 0.05}, {0.08, 0.08, 0.1}, 0.9},
                                 {"container", {0.3, 0.1, 0.045}, {0.22, 0.18, 0.09}, 0.95}};
  TaskRequest req;
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req).ok());
  EXPECT_EQ(req.task_type, "pick_place");
  EXPECT_EQ(req.task_id, 3);
  ASSERT_EQ(req.waypoints.size(), 6u);
  EXPECT_EQ(req.waypoints[0].cell, (Cell{10, -10, 9}));
  EXPECT_EQ(req.waypoints[1].cell, (Cell{10, -10, 6}));
  EXPECT_EQ(req.waypoints[1].action, "grasp");
  EXPECT_EQ(req.waypoints[2].cell, (Cell{10, -10, 11}));
  // container at cell (15, 5): place z = 1 + held cells (6), hover = max(7 + 4, top(4) + 3) = 11
  EXPECT_EQ(req.waypoints[3].cell, (Cell{15, 5, 11}));
  EXPECT_EQ(req.waypoints[4].cell, (Cell{15, 5, 7}));
  EXPECT_EQ(req.waypoints[4].action, "release");
  EXPECT_EQ(req.waypoints[4].phase, kPhaseLower);
}

TEST_F(TaskBuilderTest, UnknownAmbiguousAndBlockedTargetsAreReported) {
  Instruction ins;
  TaskRequest req;
  std::vector<Detection> dets = {{"cup", {0.2, -0.2, 0.05}, {0.08, 0.08, 0.1}, 0.9},
                                 {"can", {0.3, 0.2, 0.06}, {0.07, 0.07, 0.12}, 0.9},
                                 {"cube", {0.25, 0.0, 0.02}, {0.04, 0.04, 0.04}, 0.2}};
  ASSERT_TRUE(ParseInstruction("pickup banana", &ins).ok());
  Status s = builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("banana"), std::string::npos);
  ASSERT_TRUE(ParseInstruction("pickup an object", &ins).ok());
  s = builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("ambiguous"), std::string::npos);
  ASSERT_TRUE(ParseInstruction("pickup cube", &ins).ok());  // below min_confidence
  EXPECT_EQ(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req).code(), StatusCode::kNotFound);
  ASSERT_TRUE(ParseInstruction("pickup cup", &ins).ok());
  free_[spec_.flat({10, -10, 8})] = 0;  // something above the cup
  EXPECT_EQ(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req).code(), StatusCode::kNoSolution);
  ASSERT_TRUE(ParseInstruction("reach 900 0 0", &ins).ok());
  EXPECT_EQ(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req).code(), StatusCode::kOutOfRange);
}

TEST_F(TaskBuilderTest, ReachKeepsTheExactTargetAndReadsMetadata) {
  Instruction ins;
  TaskRequest req;
  ASSERT_TRUE(ParseInstruction("reach 200 -230 5", &ins).ok());
  ASSERT_TRUE(builder_.Build(ins, {}, free_, {4, 0, 8}, "", &req).ok());
  EXPECT_EQ(req.waypoints[0].cell, (Cell{10, -12, 0}));  // -11.5 rounds half to even, like Python
  ASSERT_TRUE(req.exact_target_m.has_value());
  TaskBuilderConfig cfg;
  EXPECT_TRUE(TaskBuilder::ConfigFromMetadata(R"({"approach_up_cells":2,"lift_up_cells":4,"place_up_cells":3})", &cfg).ok());
  EXPECT_EQ(cfg.approach_up_cells, 2);
  EXPECT_FALSE(TaskBuilder::ConfigFromMetadata("[1]", &cfg).ok());
}

}  // namespace
}  // namespace pathformer

#include "pathformer/tasks/task_builder.h"

#include <algorithm>
#include <array>
#include <cstdlib>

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

// Marks the cells of an axis-aligned box (metres, base frame) occupied, filled down to z = 0 (the
// map's column fill): a cell is occupied when its cube overlaps the box.
void OccupyBox(const LatticeSpec& spec, std::array<double, 3> lo, std::array<double, 3> hi,
               std::vector<uint8_t>* occupied) {
  const double r = spec.resolution_m;
  for (int x = spec.x_min; x <= spec.x_max; ++x)
    for (int y = spec.y_min; y <= spec.y_max; ++y)
      for (int z = spec.z_min; z <= spec.z_max; ++z) {
        const double c[3] = {x * r, y * r, z * r};
        bool in = true;
        for (int k = 0; k < 3; ++k) in = in && c[k] + r / 2 > lo[k] && c[k] - r / 2 < hi[k];
        if (in) (*occupied)[spec.flat({x, y, z})] = 1;
      }
}

// "pick can > place on table" with the can standing in the map (the arm-aware place tests).
struct CanOnTable {
  explicit CanOnTable(const LatticeSpec& spec) : occupied(spec.num_cells(), 0) {
    EXPECT_TRUE(ParseInstruction("pick can > place on table", &ins).ok());
    OccupyBox(spec, {0.267, -0.113, 0.0}, {0.333, -0.047, 0.115}, &occupied);
  }
  Instruction ins;
  std::vector<Detection> dets = {{"can", {0.30, -0.08, 0.0575}, {0.066, 0.066, 0.115}, 0.9}};
  std::vector<uint8_t> occupied;
};

// Largest occupied z under a footprint of half extents (rx, ry) cells at (x, y); -1 if none.
int HighestUnder(const LatticeSpec& spec, const std::vector<uint8_t>& occupied, int x, int y, int rx, int ry) {
  int top = -1;
  for (int i = x - rx; i <= x + rx; ++i)
    for (int j = y - ry; j <= y + ry; ++j)
      for (int z = spec.z_min; z <= spec.z_max; ++z)
        if (spec.in_bounds({i, j, z}) && occupied[spec.flat({i, j, z})]) top = std::max(top, z);
  return top;
}

TEST_F(TaskBuilderTest, TablePlaceKeepsTheCarriedFootprintClearOfOtherObjects) {
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("pick can > place on table", &ins).ok());
  // A 66 mm can (footprint +-2 cells) at (0.30, -0.08); a 10 mm phone beside it, where the first
  // of the nearest spots clear of the can would be.
  std::vector<Detection> dets = {{"can", {0.30, -0.08, 0.0575}, {0.066, 0.066, 0.115}, 0.9},
                                 {"smartphone", {0.20, -0.08, 0.005}, {0.075, 0.15, 0.01}, 0.9}};
  // The map holds the can; the phone, under the map's table margin, only the detections.
  std::vector<uint8_t> occupied(spec_.num_cells(), 0);
  OccupyBox(spec_, {0.267, -0.113, 0.0}, {0.333, -0.047, 0.115}, &occupied);
  std::vector<uint8_t> truth = occupied;
  OccupyBox(spec_, {0.1625, -0.155, 0.0}, {0.2375, -0.005, 0.01}, &truth);
  TaskRequest plain, aware;
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &plain).ok());
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &aware, &occupied).ok());
  const Cell p0 = plain.waypoints[4].cell, p1 = aware.waypoints[4].cell;
  // The corpus rule takes the column next to the pick, where the can would land on the phone and
  // on where it stood; the footprint-aware one a spot with nothing under the can.
  EXPECT_GE(HighestUnder(spec_, truth, p0[0], p0[1], 2, 2), 0);
  EXPECT_EQ(HighestUnder(spec_, truth, p1[0], p1[1], 2, 2), -1);
  EXPECT_FALSE(aware.payload_supported);
  EXPECT_EQ(p1[2], p0[2]);  // set down on the table: the same release height
  // Nearest such spot: every closer column (to the lift cell) has something under the footprint.
  const Cell lift = aware.waypoints[2].cell;
  const long d2 = long(p1[0] - lift[0]) * (p1[0] - lift[0]) + long(p1[1] - lift[1]) * (p1[1] - lift[1]);
  for (int x = spec_.x_min; x <= spec_.x_max; ++x)
    for (int y = spec_.y_min; y <= spec_.y_max; ++y)
      if (long(x - lift[0]) * (x - lift[0]) + long(y - lift[1]) * (y - lift[1]) < d2)
        EXPECT_GE(HighestUnder(spec_, truth, x, y, 2, 2), 0) << x << "," << y;
  std::vector<uint8_t> short_mask(10, 0);
  EXPECT_EQ(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &aware, &short_mask).code(), StatusCode::kInvalidArgument);
}

// The arm-aware cell test (the daemon's ArmLatticeMask) refuses the place spots where the arm
// would stand in an obstacle: the spot chosen with it is one the filter allows at the set-down and
// hover cells, and without it the same request takes a refused one.
TEST_F(TaskBuilderTest, TablePlaceSkipsCellsTheArmCannotStandAt) {
  CanOnTable can(spec_);
  const Instruction& ins = can.ins;
  const std::vector<Detection>& dets = can.dets;
  const std::vector<uint8_t>& occupied = can.occupied;
  TaskRequest plain;
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &plain, &occupied).ok());
  const Cell p0 = plain.waypoints[4].cell;
  // Refuse every cell within 3 columns of the spot the builder takes without the filter.
  struct Refuse : CellFilter {
    LatticeSpec spec;
    Cell centre{};
    int asked = 0;
    bool Allowed(int flat) override {
      ++asked;
      const Cell c = spec.unflat(flat);
      return std::abs(c[0] - centre[0]) > 3 || std::abs(c[1] - centre[1]) > 3;
    }
  } refuse;
  refuse.spec = spec_;
  refuse.centre = p0;
  TaskRequest aware;
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &aware, &occupied, &refuse).ok());
  const Cell p1 = aware.waypoints[4].cell;
  EXPECT_GT(refuse.asked, 0);
  EXPECT_TRUE(std::abs(p1[0] - p0[0]) > 3 || std::abs(p1[1] - p0[1]) > 3) << p1[0] << "," << p1[1];
  EXPECT_EQ(p1[2], p0[2]);  // still set down on the table
  // Nothing allowed anywhere: a clear refusal, not a guess.
  struct None : CellFilter {
    bool Allowed(int) override { return false; }
  } none;
  EXPECT_EQ(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &aware, &occupied, &none).code(), StatusCode::kNoSolution);
}

// The release cell itself is the place segment's goal: a spot whose release posture collides
// (beside a kettle, the wrist at the release height touching its rim while the cell below and
// the hover are clear) was taken, and the planner refused the plan ("the goal is in collision").
TEST_F(TaskBuilderTest, TablePlaceChecksTheArmAtTheReleaseCellToo) {
  CanOnTable can(spec_);
  const Instruction& ins = can.ins;
  const std::vector<Detection>& dets = can.dets;
  const std::vector<uint8_t>& occupied = can.occupied;
  TaskRequest plain;
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &plain, &occupied).ok());
  ASSERT_EQ(plain.waypoints.size(), 6u);
  const Cell release = plain.waypoints[4].cell;
  ASSERT_EQ(plain.waypoints[4].action, "release");
  struct RefuseOne : CellFilter {
    int flat = -1;
    bool Allowed(int f) override { return f != flat; }
  } refuse;
  refuse.flat = spec_.flat(release);
  TaskRequest aware;
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &aware, &occupied, &refuse).ok());
  const Cell p1 = aware.waypoints[4].cell;
  EXPECT_NE(p1, release);
  EXPECT_TRUE(p1[0] != release[0] || p1[1] != release[1]) << "another column, not the same one higher";
  for (const Waypoint& w : aware.waypoints) EXPECT_NE(w.cell, release);
}

// A set-down object rests up to a cell off its planned column and a later pick grounds it on a
// noisy detection: the runtime rule prefers table spots whose 4 neighbour columns can be picked
// from too (here beside a blocked region, as at the unreachable hole around the arm's base).
TEST_F(TaskBuilderTest, TablePlaceKeepsAPickMarginFromBlockedColumns) {
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("pick can > place on table", &ins).ok());
  // The can (map cells x 13..17, y -6..-2; footprint +-2) is picked at (15, -4): the nearest
  // spots with nothing under the footprint are 5 columns away, the first of them by flat index
  // (10, -4), beside the blocked region x <= 9; (15, -9) is as near and has the margin.
  std::vector<Detection> dets = {{"can", {0.30, -0.08, 0.0575}, {0.066, 0.066, 0.115}, 0.9}};
  std::vector<uint8_t> occupied(spec_.num_cells(), 0);
  OccupyBox(spec_, {0.267, -0.113, 0.0}, {0.333, -0.047, 0.115}, &occupied);
  std::vector<uint8_t> free = free_;
  for (int x = spec_.x_min; x <= 9; ++x)
    for (int y = spec_.y_min; y <= spec_.y_max; ++y)
      for (int z = spec_.z_min; z <= spec_.z_max; ++z) free[spec_.flat({x, y, z})] = 0;
  TaskRequest req;
  ASSERT_TRUE(builder_.Build(ins, dets, free, {15, 0, 8}, "", &req, &occupied).ok());
  const Cell lift = req.waypoints[2].cell, p = req.waypoints[4].cell, hover = req.waypoints[3].cell;
  ASSERT_EQ(lift[0], 15);
  ASSERT_EQ(lift[1], -4);
  auto column_free = [&](int x, int y) {
    for (int z = p[2] - 1; z <= hover[2]; ++z)
      if (!spec_.in_bounds({x, y, z}) || !free[spec_.flat({x, y, z})]) return false;
    return true;
  };
  EXPECT_TRUE(column_free(p[0], p[1]));
  for (auto [dx, dy] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}})
    EXPECT_TRUE(column_free(p[0] + dx, p[1] + dy)) << "neighbour " << dx << "," << dy << " of " << p[0] << "," << p[1];
  EXPECT_EQ(HighestUnder(spec_, occupied, p[0], p[1], 2, 2), -1);
  // Still as near as the nearest spot clear of the can.
  EXPECT_EQ((p[0] - lift[0]) * (p[0] - lift[0]) + (p[1] - lift[1]) * (p[1] - lift[1]), 25);
  EXPECT_NE(p[0], 10);
}

TEST_F(TaskBuilderTest, ContainerPlaceUsesAFreeSpotOrSetsTheObjectOnWhatIsInside) {
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("pick cube > place in container", &ins).ok());
  // Container 220 x 180 x 90 mm at (0.22, 0.32) with 5 mm walls; a cup (80 mm) inside, left of
  // its centre.
  const Detection container{"container", {0.22, 0.32, 0.045}, {0.22, 0.18, 0.09}, 0.95};
  std::vector<Detection> dets = {{"cube", {0.22, -0.20, 0.0225}, {0.045, 0.045, 0.045}, 0.9}, container,
                                 {"cup", {0.17, 0.32, 0.045}, {0.08, 0.08, 0.09}, 0.9}};
  std::vector<uint8_t> walls(spec_.num_cells(), 0);
  OccupyBox(spec_, {0.11, 0.23, 0.0}, {0.115, 0.41, 0.09}, &walls);
  OccupyBox(spec_, {0.325, 0.23, 0.0}, {0.33, 0.41, 0.09}, &walls);
  OccupyBox(spec_, {0.11, 0.23, 0.0}, {0.33, 0.235, 0.09}, &walls);
  OccupyBox(spec_, {0.11, 0.405, 0.0}, {0.33, 0.41, 0.09}, &walls);
  std::vector<uint8_t> occupied = walls;
  OccupyBox(spec_, {0.115, 0.235, 0.0}, {0.325, 0.405, 0.013}, &occupied);  // floor + depth noise
  OccupyBox(spec_, {0.13, 0.28, 0.0}, {0.21, 0.36, 0.09}, &occupied);    // the cup
  TaskRequest plain, aware;
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &plain).ok());
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &aware, &occupied).ok());
  EXPECT_EQ(plain.waypoints[4].cell, (Cell{11, 16, 4}));  // the centre column, over the cup's edge
  const Cell c = aware.waypoints[4].cell;
  EXPECT_LE(HighestUnder(spec_, occupied, c[0], c[1], 1, 1), 1);  // beside the cup, inside the walls
  EXPECT_EQ(c[2], plain.waypoints[4].cell[2]);                    // the floor: the corpus's height
  EXPECT_GT(c[0], 5);
  EXPECT_LT(c[0], 17);
  EXPECT_FALSE(aware.payload_supported);
  EXPECT_EQ(aware.destination, "container");

  // A can (66 mm) does not fit beside a cup at the centre: it is set on the cup, released above it.
  ASSERT_TRUE(ParseInstruction("pick can > place in container", &ins).ok());
  dets[0] = {"can", {0.22, -0.20, 0.0575}, {0.066, 0.066, 0.115}, 0.9};
  dets[2].position_m = {0.22, 0.32, 0.045};
  occupied = walls;
  OccupyBox(spec_, {0.18, 0.28, 0.0}, {0.26, 0.36, 0.09}, &occupied);
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &aware, &occupied).ok());
  const Cell s = aware.waypoints[4].cell;
  EXPECT_TRUE(aware.payload_supported);
  const int support = HighestUnder(spec_, occupied, s[0], s[1], 2, 2);
  EXPECT_EQ(support, builder_.TopCellZ(0.09));   // the cup's top cell
  EXPECT_EQ(s[2], support + 1 + builder_.TopCellZ(0.115) + 1);
  EXPECT_GE(aware.waypoints[3].cell[2], s[2] + TaskBuilderConfig().place_up_cells);
}


// "place the can next to the bottle", "move the book to the left of the kettle": a table spot
// beside the reference object, on the named side as the speaker sees it (default: facing +x, so
// left is +y), never overlapping it.
TEST_F(TaskBuilderTest, RelationalPlacesLandBesideTheReferenceObject) {
  std::vector<Detection> dets = {{"can", {0.20, -0.20, 0.0575}, {0.066, 0.066, 0.115}, 0.9},
                                 {"bottle", {0.30, 0.00, 0.125}, {0.07, 0.07, 0.25}, 0.9},
                                 {"kettle", {0.20, 0.20, 0.12}, {0.16, 0.16, 0.24}, 0.9}};
  std::vector<uint8_t> occupied(spec_.num_cells(), 0);
  OccupyBox(spec_, {0.167, -0.233, 0.0}, {0.233, -0.167, 0.115}, &occupied);
  OccupyBox(spec_, {0.265, -0.035, 0.0}, {0.335, 0.035, 0.25}, &occupied);
  OccupyBox(spec_, {0.12, 0.12, 0.0}, {0.28, 0.28, 0.24}, &occupied);
  struct Case {
    const char* text;
    int axis;        // along which the spot must be off the reference box
    double sign;
    const char* ref;
  } cases[] = {{"place the can to the left of the bottle", 1, +1, "bottle"},
               {"place the can to the right of the bottle", 1, -1, "bottle"},
               {"place the can behind the bottle", 0, +1, "bottle"},
               {"place the can in front of the kettle", 0, -1, "kettle"}};
  for (const Case& c : cases) {
    Instruction ins;
    ASSERT_TRUE(ParseInstruction(c.text, &ins).ok()) << c.text;
    TaskRequest req;
    Status s = builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req, &occupied);
    ASSERT_TRUE(s.ok()) << c.text << ": " << s.message();
    const Detection& r = std::string(c.ref) == "bottle" ? dets[1] : dets[2];
    const Cell p = req.waypoints[4].cell;
    const double spot[2] = {p[0] * 0.02, p[1] * 0.02};
    // The can's footprint (+-0.05 m as cells) ends at least 10 mm and at most 70 mm beyond the box.
    const double gap = c.sign * (spot[c.axis] - r.position_m[c.axis]) - r.size_m[c.axis] / 2 - 0.05;
    EXPECT_GE(gap, 0.01 - 1e-9) << c.text;
    EXPECT_LE(gap, 0.07 + 1e-9) << c.text;
    EXPECT_LE(std::abs(spot[1 - c.axis] - r.position_m[1 - c.axis]), r.size_m[1 - c.axis] / 2 + 0.02) << c.text;
    EXPECT_EQ(HighestUnder(spec_, occupied, p[0], p[1], 2, 2), -1) << c.text;  // nothing under the can
    EXPECT_NE(req.destination.find(c.ref), std::string::npos);
  }
  Instruction ins;
  TaskRequest req;
  ASSERT_TRUE(ParseInstruction("place the can next to the cereal", &ins).ok());
  Status s = builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req, &occupied);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.message().rfind("not found: cereal", 0), 0u) << s.message();
  ASSERT_TRUE(ParseInstruction("place the can next to the bottle", &ins).ok());
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req, &occupied).ok());
  // Everything beside the bottle blocked: a clear refusal, no spot elsewhere.
  std::vector<uint8_t> free = free_;
  for (int x = 8; x <= 22; ++x)
    for (int y = -8; y <= 8; ++y)
      for (int z = spec_.z_min; z <= spec_.z_max; ++z) free[spec_.flat({x, y, z})] = 0;
  s = builder_.Build(ins, dets, free, {4, -12, 8}, "", &req, &occupied);
  EXPECT_EQ(s.code(), StatusCode::kNoSolution);
  EXPECT_EQ(s.message().rfind("cannot place: no free table spot next to the bottle", 0), 0u) << s.message();
}

// A spot beside an anchor keeps clear of its true extent when the perceived box is 5 mm short of
// it on every side (the margin of anchor_margin_m), and a spot whose footprint holds another
// object (here thin phones the map does not show) is never taken: with every spot beside the
// anchor on a phone, a clear refusal instead of setting the box down on one.
TEST_F(TaskBuilderTest, BesideKeepsAPerceptionMarginAndNoOtherObjectUnderTheFootprint) {
  const Detection box{"box", {0.14, 0.30, 0.0515}, {0.099, 0.10, 0.103}, 0.9, "orange"};
  const Detection cereal_true{"cereal", {-0.13, 0.36, 0.13}, {0.08, 0.197, 0.26}, 0.9, "orange"};
  Detection cereal_seen = cereal_true;
  cereal_seen.size_m = {0.07, 0.187, 0.25};
  std::vector<uint8_t> occupied(spec_.num_cells(), 0);
  OccupyBox(spec_, {-0.17, 0.26, 0.0}, {-0.09, 0.46, 0.26}, &occupied);
  OccupyBox(spec_, {0.09, 0.25, 0.0}, {0.19, 0.35, 0.10}, &occupied);
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("put the orange box beside the cereal box", &ins).ok());
  TaskRequest req;
  ASSERT_TRUE(builder_.Build(ins, {box, cereal_seen}, free_, {4, 0, 8}, "", &req, &occupied).ok());
  const Cell p = req.waypoints[4].cell;
  // The box's footprint (+-0.05 m as cells) against the true cereal box: at least 10 mm apart.
  const double gx = std::abs(p[0] * 0.02 - cereal_true.position_m[0]) - cereal_true.size_m[0] / 2 - 0.05;
  const double gy = std::abs(p[1] * 0.02 - cereal_true.position_m[1]) - cereal_true.size_m[1] / 2 - 0.05;
  EXPECT_GE(std::max(gx, gy), 0.01 - 1e-9) << p[0] << "," << p[1];
  // Phones all around the cereal box, 10 mm thick (under the map's table margin).
  std::vector<Detection> dets = {box, cereal_seen};
  for (double x = -0.40; x <= 0.14; x += 0.06)
    for (double y = 0.10; y <= 0.62; y += 0.06)
      if (std::abs(x + 0.13) > 0.06 || std::abs(y - 0.36) > 0.12) dets.push_back({"smartphone", {x, y, 0.005}, {0.05, 0.05, 0.01}, 0.9});
  Status s = builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req, &occupied);
  EXPECT_EQ(s.code(), StatusCode::kNoSolution) << req.waypoints[4].cell[0] << "," << req.waypoints[4].cell[1];
  EXPECT_EQ(s.message().rfind("cannot place: no free table spot next to the cereal", 0), 0u) << s.message();
}

TEST_F(TaskBuilderTest, AmbiguousReferencesAndAFullContainerAreRefused) {
  std::vector<Detection> dets = {{"cup", {0.20, -0.20, 0.045}, {0.08, 0.08, 0.09}, 0.9, "red"},
                                 {"cup", {0.20, 0.10, 0.045}, {0.08, 0.08, 0.09}, 0.9, "red"},
                                 {"cube", {0.30, -0.10, 0.0225}, {0.045, 0.045, 0.045}, 0.9},
                                 {"container", {0.22, 0.32, 0.045}, {0.22, 0.18, 0.09}, 0.95}};
  Instruction ins;
  TaskRequest req;
  ASSERT_TRUE(ParseInstruction("pick up the red cup and place it in the container", &ins).ok());
  Status s = builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message().rfind("ambiguous: 2 red cups; say which", 0), 0u) << s.message();
  ASSERT_TRUE(ParseInstruction("pick up the red cup on the right and place it in the container", &ins).ok());
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req).ok());
  EXPECT_EQ(req.waypoints[1].cell[1], -10);  // the cup at y = -0.20 (right of the speaker facing +x)
  // A container whose floor is covered everywhere (and blocked above the clutter): full.
  std::vector<uint8_t> occupied(spec_.num_cells(), 0);
  OccupyBox(spec_, {0.11, 0.23, 0.0}, {0.33, 0.41, 0.09}, &occupied);
  std::vector<uint8_t> free = free_;
  for (int x = 5; x <= 17; ++x)
    for (int y = 11; y <= 21; ++y)
      for (int z = 0; z <= 8; ++z) free[spec_.flat({x, y, z})] = 0;
  ASSERT_TRUE(ParseInstruction("put the cube in the bin", &ins).ok());
  s = builder_.Build(ins, dets, free, {4, 0, 8}, "", &req, &occupied);
  EXPECT_EQ(s.code(), StatusCode::kNoSolution);
  EXPECT_EQ(s.message(), "cannot place: container full");
  // A relative reach from the start cell: 40 mm up from (4, 0, 8) is cell (4, 0, 10).
  ASSERT_TRUE(ParseInstruction("move 4 cm up", &ins).ok());
  ASSERT_TRUE(builder_.Build(ins, dets, free_, {4, 0, 8}, "", &req).ok());
  EXPECT_EQ(req.waypoints[0].cell, (Cell{4, 0, 10}));
}

}  // namespace
}  // namespace pathformer

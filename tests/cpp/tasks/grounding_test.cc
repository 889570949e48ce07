#include "pathformer/tasks/grounding.h"

#include <gtest/gtest.h>

namespace pathformer {
namespace {

// The object a phrase grounds to, or the status message.
std::string Ground(const std::string& text, const std::vector<Detection>& dets, const GroundingConfig& cfg = {}) {
  Instruction ins;
  Status s = ParseInstruction(text, &ins);
  if (!s.ok()) return "parse: " + s.message();
  const Detection* d = nullptr;
  s = GroundRef(ins.steps[0].what, dets, cfg, GroundRole::kPick, &d);
  if (!s.ok()) return s.message();
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%s@%.0f,%.0f", d->label.c_str(), d->position_m[0] * 1000, d->position_m[1] * 1000);
  return buf;
}

Detection Det(const char* label, double x, double y, const char* colour = "", double size = 0.08) {
  return {label, {x, y, 0.05}, {size, size, 0.1}, 0.9, colour};
}

// Facing +x (the default speaker): left is +y, front is -x.
TEST(Grounding, ColourSideOrdinalAndAnchor) {
  const std::vector<Detection> dets = {Det("cup", 0.25, 0.10, "red"), Det("cup", 0.25, -0.10, "blue"),
                                       Det("cup", 0.35, 0.00, "red"), Det("bottle", 0.20, -0.20),
                                       Det("can", 0.20, 0.00), Det("can", 0.30, 0.00), Det("can", 0.40, 0.00),
                                       Det("container", 0.30, 0.30)};
  EXPECT_EQ(Ground("pick up the blue cup", dets), "cup@250,-100");
  EXPECT_EQ(Ground("pick up the red cup", dets), "ambiguous: 2 red cups; say which (e.g. the left one, the one nearest the container)");
  EXPECT_EQ(Ground("pick up the left red cup", dets), "cup@250,100");
  EXPECT_EQ(Ground("pick up the cup on the right", dets), "cup@250,-100");
  EXPECT_EQ(Ground("pick up the cup nearest the bottle", dets), "cup@250,-100");
  EXPECT_EQ(Ground("pick up the red cup nearest the bottle", dets), "cup@350,0");
  EXPECT_EQ(Ground("pick up the red cup farthest from the bottle", dets), "cup@250,100");
  EXPECT_EQ(Ground("pick the second can from the front", dets), "can@300,0");
  EXPECT_EQ(Ground("pick the last can from the front", dets), "can@400,0");
  EXPECT_EQ(Ground("pick the first can from the back", dets), "can@400,0");
  EXPECT_EQ(Ground("pick the fourth can from the front", dets), "not found: a 4th can (3 cans seen)");
  EXPECT_EQ(Ground("pick up the kettle", dets).rfind("not found: kettle (seen: ", 0), 0u);
  EXPECT_EQ(Ground("pick up the green cup", dets).rfind("not found: green cup", 0), 0u);
  EXPECT_EQ(Ground("pick up the can nearest the kettle", dets).rfind("not found: kettle", 0), 0u);
  EXPECT_EQ(Ground("pick up the container", dets).rfind("not found: container", 0), 0u);  // not graspable
  // Facing -y (the speaker stands on the robot's left side): their left is +x.
  GroundingConfig side;
  side.viewer_forward_xy = {0.0, -1.0};
  EXPECT_EQ(Ground("pick the leftmost can", dets, side), "can@400,0");
}

TEST(Grounding, QualifiersNeedAClearMargin) {
  // Two cans 10 mm apart along the speaker's left: neither is "the left one".
  std::vector<Detection> dets = {Det("can", 0.25, 0.000), Det("can", 0.26, 0.010)};
  EXPECT_NE(Ground("pick the left can", dets).find("ambiguous"), std::string::npos);
  dets[1].position_m[1] = 0.05;
  EXPECT_EQ(Ground("pick the left can", dets), "can@260,50");
  // Size: 10 % larger is not "the big one"; 50 % is.
  dets = {Det("cup", 0.25, 0.1, "", 0.080), Det("cup", 0.25, -0.1, "", 0.0824)};
  EXPECT_NE(Ground("pick up the big cup", dets).find("same size"), std::string::npos);
  dets[1].size_m = {0.1, 0.1, 0.1};
  EXPECT_EQ(Ground("pick up the big cup", dets), "cup@250,-100");
  EXPECT_EQ(Ground("pick up the small cup", dets), "cup@250,100");
  // One cup: "the big cup" needs no comparison.
  EXPECT_EQ(Ground("pick up the big cup", {dets[0]}), "cup@250,100");
}

TEST(Grounding, ColourIsUsedOnlyWhenPerceptionReportsIt) {
  // No colour reported: "the red cup" cannot be confirmed, even for a single cup.
  std::vector<Detection> dets = {Det("cup", 0.25, 0.1)};
  EXPECT_EQ(Ground("pick up the red cup", dets).rfind("cannot tell colour", 0), 0u);
  EXPECT_EQ(Ground("pick up the cup", dets), "cup@250,100");
  // Perception's names are canonicalised ("gray" is grey).
  dets = {Det("cup", 0.25, 0.1, "Gray"), Det("cup", 0.25, -0.1, "white")};
  EXPECT_EQ(Ground("pick up the grey mug", dets), "cup@250,100");
  // Low-confidence detections do not count.
  dets = {Det("cup", 0.25, 0.1), Det("cup", 0.25, -0.1)};
  dets[1].confidence = 0.1;
  EXPECT_EQ(Ground("pick up the cup", dets), "cup@250,100");
  ObjectRef box;
  box.label = "box";
  EXPECT_EQ(PluralPhrase(box, 3), "3 boxes");
}

}  // namespace
}  // namespace pathformer

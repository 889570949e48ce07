#include "pathformer/perception/object_classifier.h"

#include <gtest/gtest.h>

#include "pathformer/perception/color_namer.h"

namespace pathformer {
namespace {

ObjectGeometry MidSized(const ObjectClass& c) {
  ObjectGeometry g;
  g.shape = c.shape;
  double s[3];
  for (int k = 0; k < 3; ++k) s[k] = 0.5 * (c.size_min_m[k] + c.size_max_m[k]);
  g.size_m = Eigen::Vector3d(std::max(s[0], s[1]), std::min(s[0], s[1]), s[2]);
  return g;
}

TEST(ObjectCatalogue, IsTheCompiledObjectsJson) {
  const ObjectCatalogue& c = ObjectCatalogue::Default();
  ASSERT_GE(c.classes.size(), 10u);
  const int cup = c.FindClass("cup");
  ASSERT_GE(cup, 0);
  EXPECT_EQ(c.classes[cup].shape, ObjectShape::kCylinder);
  EXPECT_DOUBLE_EQ(c.classes[cup].size_min_m[0], 2 * 0.035) << "radius doubled";
  EXPECT_TRUE(c.classes[cup].graspable);
  EXPECT_GE(c.FindColor("red"), 0);
  ObjectCatalogue bad;
  EXPECT_FALSE(ObjectCatalogue::FromJson("{", &bad).ok());
  EXPECT_FALSE(ObjectCatalogue::FromJson(R"({"colors": {"red": [1, 0, 0]}, "graspable": [],
      "classes": {"x": {"shape": "cone", "size_m": [[0.1, 0.2]], "palette": ["red"]}}})", &bad).ok());
  EXPECT_FALSE(ObjectCatalogue::FromJson(R"({"colors": {"red": [1, 0, 0]}, "graspable": [],
      "classes": {"x": {"shape": "box", "size_m": [[0.1, 0.2], [0.1, 0.2], [0.1, 0.2]], "palette": ["teal"]}}})",
                                         &bad).ok());
}

TEST(ObjectClassifier, EveryClassAtItsMidSizeIsRecognised) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  ObjectClassifier clf(cat);
  for (size_t i = 0; i < cat.classes.size(); ++i) {
    const ObjectLabel l = clf.Classify(MidSized(cat.classes[i]));
    ASSERT_GE(l.class_index, 0) << cat.classes[i].label;
    EXPECT_EQ(cat.classes[l.class_index].label, cat.classes[i].label);
    EXPECT_GT(l.confidence, 0.3) << cat.classes[i].label;
  }
}

TEST(ObjectClassifier, ColourTellsApartAndUnlikeObjectsAreUnknown) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  ObjectClassifier clf(cat);
  ObjectGeometry cup = MidSized(cat.classes[cat.FindClass("cup")]);
  cup.has_color = true;
  const auto& red = cat.colors[cat.FindColor("red")].rgb;
  for (int k = 0; k < 3; ++k) cup.mean_rgb[k] = static_cast<float>(0.7 * 255 * red[k]);  // shaded red
  const ObjectLabel l = clf.Classify(cup);
  EXPECT_EQ(cat.colors[l.color.index].name, "red");
  EXPECT_GT(l.color.confidence, 0.5);
  // A huge slab matches nothing.
  ObjectGeometry slab;
  slab.shape = ObjectShape::kBox;
  slab.size_m = Eigen::Vector3d(0.6, 0.5, 0.4);
  EXPECT_EQ(clf.Classify(slab).class_index, -1);
  // A colour off the class's palette lowers the class's score.
  const int phone = cat.FindClass("smartphone");
  EXPECT_LT(clf.Score(MidSized(cat.classes[phone]), phone, cat.FindColor("yellow")),
            clf.Score(MidSized(cat.classes[phone]), phone, cat.FindColor("black")));
}

// Cases from the trials' own scenes (python -m pathformer.trials.frames, 320x240), where the
// tolerant share-of-scores rule gave a confidence below the planner's floor or the wrong class.
ObjectGeometry Seen(ObjectShape shape, double l, double w, double h, double hull) {
  ObjectGeometry g;
  g.shape = shape;
  g.size_m = Eigen::Vector3d(l, w, h);
  g.hull_fill = hull;
  return g;
}

TEST(ObjectClassifier, TellsNeighbouringClassesApartWithConfidence) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  ObjectClassifier clf(cat);
  auto label = [&](const ObjectLabel& l) { return l.class_index >= 0 ? cat.classes[l.class_index].label : "unknown"; };
  // A can (66 mm, 115 mm tall) measured a little wide: between the can's and the cup's ranges.
  ObjectLabel l = clf.Classify(Seen(ObjectShape::kCylinder, 0.068, 0.068, 0.116, 0.81));
  EXPECT_EQ(label(l), "can");
  EXPECT_GE(l.confidence, 0.5);
  // A small cube whose noisy corners made it look round: no cylinder class is that small.
  l = clf.Classify(Seen(ObjectShape::kCylinder, 0.045, 0.045, 0.045, 0.85));
  EXPECT_EQ(label(l), "cube");
  EXPECT_GE(l.confidence, 0.5);
  // A clearly square box at the small end of its range is not a cup, although a cup's diameter
  // range is narrower.
  l = clf.Classify(Seen(ObjectShape::kBox, 0.085, 0.080, 0.098, 1.0));
  EXPECT_EQ(label(l), "box");
  // A cup stays a cup.
  l = clf.Classify(Seen(ObjectShape::kCylinder, 0.077, 0.077, 0.090, 0.82));
  EXPECT_EQ(label(l), "cup");
  EXPECT_GE(l.confidence, 0.5);
}

TEST(ColorNamer, NamesEveryCatalogueColourUnderShading) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  ColorNamer namer(cat);
  for (const NamedColor& c : cat.colors) {
    for (double shade : {0.55, 0.8, 1.0}) {
      float rgb[3];
      for (int k = 0; k < 3; ++k) rgb[k] = static_cast<float>(255.0 * std::min(1.0, shade * c.rgb[k] + (c.name == "white" ? 0.1 : 0.0)));
      const ColorName n = namer.Name(rgb);
      ASSERT_GE(n.index, 0);
      EXPECT_EQ(cat.colors[n.index].name, c.name) << "shade " << shade;
    }
  }
}

// The strips a trial's camera sees of objects partly behind others (bench perception --verbose on
// the D3 trials' frames): cut extents are lower bounds once the fit marks the side open.
TEST(ObjectClassifier, AnOpenExtentIsALowerBoundButASliverIsNoBook) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  ObjectClassifier clf(cat);
  auto seen = [](double l, double w, double h, double hull) {
    ObjectGeometry g;
    g.shape = ObjectShape::kBox;
    g.size_m = Eigen::Vector3d(l, w, h);
    g.hull_fill = hull;
    return g;
  };
  struct Case {
    ObjectGeometry g;
    std::uint8_t open;
    const char* label;
  };
  const Case cases[] = {
      {seen(0.163, 0.039, 0.014, 0.77), ObjectGeometry::kOpenShortPlus, "smartphone"},  // half hidden across
      {seen(0.075, 0.070, 0.013, 0.85), ObjectGeometry::kOpenShortMinus, "smartphone"},  // half hidden along
      {seen(0.064, 0.039, 0.113, 0.76), ObjectGeometry::kOpenShortPlus, "can"},          // a crescent of a can
      {seen(0.076, 0.050, 0.086, 0.77), ObjectGeometry::kOpenShortPlus, "cup"},
  };
  for (const Case& c : cases) {
    const ObjectLabel whole = clf.Classify(c.g);
    EXPECT_TRUE(whole.class_index < 0 || whole.confidence < 0.5) << c.label << ": as if seen whole, it fits no class";
    ObjectGeometry g = c.g;
    g.open_sides = c.open;
    const ObjectLabel part = clf.Classify(g);
    ASSERT_GE(part.class_index, 0) << c.label;
    EXPECT_EQ(cat.classes[part.class_index].label, c.label);
    EXPECT_GE(part.confidence, 0.5) << c.label << ": above the planner's floor";
  }
  // A 44 x 17 mm sliver by a container's wall is 21 mm high like a book, but no fair share of one:
  // not a book, and nothing the tracker would report.
  ObjectGeometry sliver = seen(0.044, 0.017, 0.021, 0.68);
  sliver.open_sides = ObjectGeometry::kOpenLongPlus | ObjectGeometry::kOpenShortPlus;
  const ObjectLabel sl = clf.Classify(sliver);
  EXPECT_TRUE(sl.class_index < 0 || (cat.classes[sl.class_index].label != "book" && sl.confidence < 0.5))
      << (sl.class_index >= 0 ? cat.classes[sl.class_index].label : "") << " " << sl.confidence;
}

}  // namespace
}  // namespace pathformer

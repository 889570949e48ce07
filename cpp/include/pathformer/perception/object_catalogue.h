// The tabletop object classes perception can name: shape, size ranges and the colours each may
// wear, plus the named colours. The one definition is python_train/pathformer/objects.json (the
// scene generator and the twin read it too); Default() parses the copy compiled into the core.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pathformer/common/status.h"

namespace pathformer {

enum class ObjectShape { kBox, kCylinder, kContainer };
const char* ObjectShapeName(ObjectShape shape);

struct ObjectClass {
  std::string label;
  ObjectShape shape = ObjectShape::kBox;
  // Full extents, metres. Box / container: (x, y, h) with x, y the two footprint sides in the
  // file's order; cylinder: (diameter, diameter, h) (the file's radius doubled).
  std::array<double, 3> size_min_m{};
  std::array<double, 3> size_max_m{};
  std::vector<std::string> palette;  // colour names this class may wear
  bool graspable = false;
};

struct NamedColor {
  std::string name;
  std::array<double, 3> rgb{};  // linear, [0, 1]
};

struct ObjectCatalogue {
  std::vector<ObjectClass> classes;
  std::vector<NamedColor> colors;

  // The classes of python_train/pathformer/objects.json as compiled in.
  static const ObjectCatalogue& Default();
  // Parses objects.json text; every class needs a known shape, sizes with 0 < min <= max and a
  // palette of known colour names.
  static Status FromJson(const std::string& text, ObjectCatalogue* out);

  int FindClass(const std::string& label) const;  // index or -1
  int FindColor(const std::string& name) const;   // index or -1
};

}  // namespace pathformer

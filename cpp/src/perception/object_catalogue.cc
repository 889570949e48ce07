#include "pathformer/perception/object_catalogue.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "pathformer/perception/object_catalogue_default.h"

namespace pathformer {

const char* ObjectShapeName(ObjectShape shape) {
  switch (shape) {
    case ObjectShape::kBox: return "box";
    case ObjectShape::kCylinder: return "cylinder";
    case ObjectShape::kContainer: return "container";
  }
  return "?";
}

Status ObjectCatalogue::FromJson(const std::string& text, ObjectCatalogue* out) {
  if (out == nullptr) return InvalidArgument("object catalogue: null output");
  *out = ObjectCatalogue();
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    for (const auto& [name, rgb] : j.at("colors").items()) {
      NamedColor c;
      c.name = name;
      for (int k = 0; k < 3; ++k) c.rgb[k] = rgb.at(k).get<double>();
      out->colors.push_back(c);
    }
    const auto& graspable = j.at("graspable");
    for (const auto& [label, cj] : j.at("classes").items()) {
      ObjectClass c;
      c.label = label;
      const std::string shape = cj.at("shape").get<std::string>();
      const auto& size = cj.at("size_m");
      if (shape == "box" || shape == "container") {
        c.shape = shape == "box" ? ObjectShape::kBox : ObjectShape::kContainer;
        if (size.size() != 3) return InvalidArgument("object catalogue: " + label + " needs 3 size ranges");
        for (int k = 0; k < 3; ++k) {
          c.size_min_m[k] = size.at(k).at(0).get<double>();
          c.size_max_m[k] = size.at(k).at(1).get<double>();
        }
      } else if (shape == "cylinder") {
        c.shape = ObjectShape::kCylinder;
        if (size.size() != 2) return InvalidArgument("object catalogue: " + label + " needs 2 size ranges");
        for (int k = 0; k < 2; ++k) {
          c.size_min_m[k] = 2.0 * size.at(0).at(0).get<double>();
          c.size_max_m[k] = 2.0 * size.at(0).at(1).get<double>();
        }
        c.size_min_m[2] = size.at(1).at(0).get<double>();
        c.size_max_m[2] = size.at(1).at(1).get<double>();
      } else {
        return InvalidArgument("object catalogue: " + label + " has unknown shape '" + shape + "'");
      }
      for (int k = 0; k < 3; ++k) {
        if (!(c.size_min_m[k] > 0.0 && c.size_min_m[k] <= c.size_max_m[k])) {
          return InvalidArgument("object catalogue: " + label + " has an empty size range");
        }
      }
      for (const auto& p : cj.at("palette")) c.palette.push_back(p.get<std::string>());
      c.graspable = std::find(graspable.begin(), graspable.end(), label) != graspable.end();
      out->classes.push_back(c);
    }
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgument(std::string("object catalogue: ") + e.what());
  }
  for (const ObjectClass& c : out->classes) {
    for (const std::string& p : c.palette) {
      if (out->FindColor(p) < 0) return InvalidArgument("object catalogue: " + c.label + " wears unknown colour " + p);
    }
  }
  if (out->classes.empty() || out->colors.empty()) return InvalidArgument("object catalogue: no classes or colours");
  return Status::Ok();
}

const ObjectCatalogue& ObjectCatalogue::Default() {
  static const ObjectCatalogue catalogue = [] {
    ObjectCatalogue c;
    const Status s = FromJson(object_catalogue_default::kObjectsJson, &c);
    if (!s.ok()) {  // the build compiled a broken objects.json: nothing sensible can run
      std::fprintf(stderr, "pathformer: compiled-in objects.json is invalid: %s\n", s.ToString().c_str());
      std::abort();
    }
    return c;
  }();
  return catalogue;
}

int ObjectCatalogue::FindClass(const std::string& label) const {
  for (size_t i = 0; i < classes.size(); ++i) {
    if (classes[i].label == label) return static_cast<int>(i);
  }
  return -1;
}

int ObjectCatalogue::FindColor(const std::string& name) const {
  for (size_t i = 0; i < colors.size(); ++i) {
    if (colors[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace pathformer

#include "pathformer/lattice/lattice_spec.h"

#include <cstdint>

#include <nlohmann/json.hpp>

namespace pathformer {

bool ParseLatticeSpec(const std::string& json_text, LatticeSpec* spec, std::string* error) {
  nlohmann::json j = nlohmann::json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    *error = "lattice spec is not a JSON object";
    return false;
  }
  LatticeSpec s;
  const char* int_keys[] = {"x_min", "x_max", "y_min", "y_max", "z_min", "z_max"};
  int* int_fields[] = {&s.x_min, &s.x_max, &s.y_min, &s.y_max, &s.z_min, &s.z_max};
  for (int i = 0; i < 6; ++i) {
    auto it = j.find(int_keys[i]);
    if (it == j.end() || !it->is_number_integer()) {
      *error = std::string("lattice spec: missing integer '") + int_keys[i] + "'";
      return false;
    }
    // Bounded before the extents and the cell count are computed in int (no overflow).
    constexpr int64_t kMaxAbsIndex = 1 << 16;
    const int64_t v = it->is_number_unsigned() ? (it->get<uint64_t>() > uint64_t(kMaxAbsIndex) ? kMaxAbsIndex + 1 : int64_t(it->get<uint64_t>()))
                                               : it->get<int64_t>();
    if (v < -kMaxAbsIndex || v > kMaxAbsIndex) {
      *error = std::string("lattice spec: '") + int_keys[i] + "' is out of range";
      return false;
    }
    *int_fields[i] = static_cast<int>(v);
  }
  auto r = j.find("resolution_m");
  if (r == j.end() || !r->is_number() || !(r->get<double>() > 0.0)) {
    *error = "lattice spec: 'resolution_m' must be a positive number";
    return false;
  }
  s.resolution_m = r->get<double>();
  if (s.sx() <= 0 || s.sy() <= 0 || s.sz() <= 0 ||
      int64_t{s.sx()} * s.sy() * s.sz() > (1 << 24)) {
    *error = "lattice spec: empty or oversized cell ranges";
    return false;
  }
  auto m = j.find("moves");
  if (m != j.end()) {
    if (!m->is_array() || m->size() != kMoves.size()) {
      *error = "lattice spec: move vocabulary differs from the runtime's";
      return false;
    }
    for (size_t i = 0; i < kMoves.size(); ++i) {
      const auto& mv = (*m)[i];
      if (!mv.is_array() || mv.size() != 3 || mv[0] != kMoves[i][0] || mv[1] != kMoves[i][1] ||
          mv[2] != kMoves[i][2]) {
        *error = "lattice spec: move vocabulary differs from the runtime's";
        return false;
      }
    }
  }
  *spec = s;
  return true;
}

std::string CellText(const Cell& c) {
  return "(" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) + ")";
}

}  // namespace pathformer

#include "pathformer/tasks/payload_clearance.h"

#include <algorithm>
#include <string>

namespace pathformer {

Status PayloadClearance::Set(const std::vector<uint8_t>& obstacles, const Payload& payload,
                             const std::vector<std::array<int, 2>>& exempt_columns) {
  if (static_cast<int>(obstacles.size()) != spec_.num_cells())
    return InvalidArgument("payload clearance: obstacle mask has " + std::to_string(obstacles.size()) +
                           " cells, the lattice " + std::to_string(spec_.num_cells()));
  if (payload.below_cells < 0 || payload.rx_cells < 0 || payload.ry_cells < 0 || config_.margin_xy_cells < 0)
    return InvalidArgument("payload clearance: negative payload size or margin");
  obstacles_ = obstacles;
  payload_ = payload;
  exempt_ = exempt_columns;
  return Status::Ok();
}

bool PayloadClearance::Exempt(int x, int y) const {
  for (const auto& c : exempt_)
    if (c[0] == x && c[1] == y) return true;
  return false;
}

bool PayloadClearance::Clear(const Cell& tcp) const {
  if (!payload_.present() || obstacles_.empty() || Exempt(tcp[0], tcp[1])) return true;
  const int bottom = tcp[2] - payload_.below_cells;
  if (bottom <= spec_.z_min) return false;  // it would reach into the table
  const int rx = payload_.rx_cells + config_.margin_xy_cells, ry = payload_.ry_cells + config_.margin_xy_cells;
  for (int x = tcp[0] - rx; x <= tcp[0] + rx; ++x)
    for (int y = tcp[1] - ry; y <= tcp[1] + ry; ++y)
      for (int z = std::max(bottom, spec_.z_min); z < tcp[2]; ++z) {
        const Cell c{x, y, z};
        if (spec_.in_bounds(c) && obstacles_[spec_.flat(c)] != 0) return false;
      }
  return true;
}

int PayloadClearance::FirstBlocked(const std::vector<Cell>& cells) const {
  for (size_t i = 0; i < cells.size(); ++i)
    if (!Clear(cells[i])) return static_cast<int>(i);
  return -1;
}

int PayloadClearance::Restrict(std::vector<uint8_t>* free) const {
  if (free == nullptr || static_cast<int>(free->size()) != spec_.num_cells() || !payload_.present()) return 0;
  int removed = 0;
  for (int i = 0; i < spec_.num_cells(); ++i) {
    if ((*free)[i] == 0) continue;
    if (!Clear(spec_.unflat(i))) {
      (*free)[i] = 0;
      ++removed;
    }
  }
  return removed;
}

}  // namespace pathformer

#include "pathformer/planning/eval_corpus.h"

#include <zlib.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>

namespace pathformer {
namespace {

bool ReadFile(const std::string& path, std::vector<std::uint8_t>* bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  bytes->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return true;
}

std::uint64_t Le(const std::uint8_t* p, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// One member of the central directory.
struct ZipEntry {
  std::string name;
  int method = 0;
  std::uint32_t crc = 0;
  std::uint64_t comp_size = 0, size = 0, local_offset = 0;
};

Status ListZip(const std::vector<std::uint8_t>& z, const std::string& what,
               std::vector<ZipEntry>* entries) {
  const std::size_t n = z.size();
  if (n < 22) return InvalidArgument(what + " is not a zip archive (too short)");
  std::size_t eocd = std::string::npos;
  const std::size_t lowest = n > 22 + 65535 ? n - 22 - 65535 : 0;
  for (std::size_t i = n - 22 + 1; i-- > lowest;) {
    if (Le(&z[i], 4) == 0x06054b50) {
      eocd = i;
      break;
    }
  }
  if (eocd == std::string::npos) return InvalidArgument(what + " is not a zip archive (no end record)");
  std::uint64_t count = Le(&z[eocd + 10], 2);
  std::uint64_t cd_size = Le(&z[eocd + 12], 4);
  std::uint64_t cd_off = Le(&z[eocd + 16], 4);
  if ((count == 0xFFFF || cd_size == 0xFFFFFFFF || cd_off == 0xFFFFFFFF) && eocd >= 20 &&
      Le(&z[eocd - 20], 4) == 0x07064b50) {  // zip64 end-of-central-directory locator
    const std::uint64_t rec = Le(&z[eocd - 20 + 8], 8);
    if (rec + 56 > n || Le(&z[rec], 4) != 0x06064b50) return InvalidArgument(what + ": bad zip64 record");
    count = Le(&z[rec + 32], 8);
    cd_size = Le(&z[rec + 40], 8);
    cd_off = Le(&z[rec + 48], 8);
  }
  if (cd_off + cd_size > n) return InvalidArgument(what + ": central directory outside the file");
  std::size_t p = cd_off;
  for (std::uint64_t e = 0; e < count; ++e) {
    if (p + 46 > n || Le(&z[p], 4) != 0x02014b50) return InvalidArgument(what + ": corrupt central directory");
    ZipEntry ze;
    ze.method = static_cast<int>(Le(&z[p + 10], 2));
    ze.crc = static_cast<std::uint32_t>(Le(&z[p + 16], 4));
    ze.comp_size = Le(&z[p + 20], 4);
    ze.size = Le(&z[p + 24], 4);
    const std::size_t name_len = Le(&z[p + 28], 2), extra_len = Le(&z[p + 30], 2),
                      comment_len = Le(&z[p + 32], 2);
    ze.local_offset = Le(&z[p + 42], 4);
    if (p + 46 + name_len + extra_len + comment_len > n) return InvalidArgument(what + ": corrupt central directory");
    ze.name.assign(reinterpret_cast<const char*>(&z[p + 46]), name_len);
    // zip64 extended information: the 8-byte fields that overflowed, in this order.
    for (std::size_t x = p + 46 + name_len; x + 4 <= p + 46 + name_len + extra_len;) {
      const std::size_t id = Le(&z[x], 2), len = Le(&z[x + 2], 2);
      if (id == 0x0001) {
        std::size_t q = x + 4;
        for (std::uint64_t* f : {&ze.size, &ze.comp_size, &ze.local_offset}) {
          if (*f == 0xFFFFFFFF && q + 8 <= x + 4 + len) {
            *f = Le(&z[q], 8);
            q += 8;
          }
        }
      }
      x += 4 + len;
    }
    entries->push_back(ze);
    p += 46 + name_len + extra_len + comment_len;
  }
  return Status::Ok();
}

Status ExtractZipMember(const std::vector<std::uint8_t>& z, const ZipEntry& e, const std::string& what,
                        std::vector<std::uint8_t>* out) {
  const std::size_t n = z.size();
  if (e.local_offset + 30 > n || Le(&z[e.local_offset], 4) != 0x04034b50) {
    return InvalidArgument(what + ": corrupt local header of " + e.name);
  }
  const std::size_t data = e.local_offset + 30 + Le(&z[e.local_offset + 26], 2) +
                           Le(&z[e.local_offset + 28], 2);
  if (data + e.comp_size > n) return InvalidArgument(what + ": member " + e.name + " is truncated");
  if (e.size > (std::uint64_t{1} << 34)) return InvalidArgument(what + ": member " + e.name + " is too large");
  out->assign(e.size, 0);
  if (e.method == 0) {
    if (e.comp_size != e.size) return InvalidArgument(what + ": stored member size mismatch");
    std::memcpy(out->data(), &z[data], e.size);
  } else if (e.method == 8) {
    z_stream s{};
    if (inflateInit2(&s, -MAX_WBITS) != Z_OK) return Internal("zlib inflateInit2 failed");
    // Feed and drain in chunks: avail_in / avail_out are 32-bit.
    std::uint64_t in_left = e.comp_size, out_left = e.size;
    s.next_in = const_cast<Bytef*>(&z[data]);
    s.next_out = out->data();
    int rc = Z_OK;
    while (rc == Z_OK) {
      if (s.avail_in == 0 && in_left > 0) {
        s.avail_in = static_cast<uInt>(std::min<std::uint64_t>(in_left, 1u << 30));
        in_left -= s.avail_in;
      }
      if (s.avail_out == 0 && out_left > 0) {
        s.avail_out = static_cast<uInt>(std::min<std::uint64_t>(out_left, 1u << 30));
        out_left -= s.avail_out;
      }
      rc = inflate(&s, Z_NO_FLUSH);  // Z_BUF_ERROR: no progress possible (truncated input)
    }
    const std::uint64_t out_done = e.size - out_left - s.avail_out;
    inflateEnd(&s);
    if (rc != Z_STREAM_END || out_done != e.size) {
      return InvalidArgument(what + ": member " + e.name + " does not inflate (corrupt archive)");
    }
  } else {
    return InvalidArgument(what + ": member " + e.name + " uses unsupported compression method " +
                           std::to_string(e.method));
  }
  const uLong crc = crc32_z(crc32(0L, Z_NULL, 0), out->data(), out->size());
  if (crc != e.crc) return InvalidArgument(what + ": member " + e.name + " fails its CRC check");
  return Status::Ok();
}

bool ParseCell(const nlohmann::json& j, Cell* c) {
  if (!j.is_array() || j.size() != 3) return false;
  for (int a = 0; a < 3; ++a) {
    if (!j[a].is_number_integer()) return false;
    (*c)[a] = j[a].get<int>();
  }
  return true;
}

Status ParseTrajectory(const nlohmann::json& r, CorpusTrajectory* t) {
  if (!r.is_object()) return InvalidArgument("not a JSON object");
  for (const char* k : {"id", "scene", "split", "task", "start", "waypoints", "path"}) {
    if (!r.contains(k)) return InvalidArgument(std::string("missing key '") + k + "'");
  }
  t->id = r["id"];
  if (!r["scene"].is_number_integer() || r["scene"].get<int>() < 0) return InvalidArgument("bad 'scene'");
  t->scene = r["scene"].get<int>();
  if (!r["split"].is_string() || !r["task"].is_string()) return InvalidArgument("bad 'split' / 'task'");
  t->split = r["split"].get<std::string>();
  t->task = r["task"].get<std::string>();
  if (!ParseCell(r["start"], &t->start)) return InvalidArgument("bad 'start'");
  if (!r["waypoints"].is_array()) return InvalidArgument("bad 'waypoints'");
  for (const auto& w : r["waypoints"]) {
    CorpusWaypoint cw;
    if (!w.is_object() || !w.contains("cell") || !ParseCell(w["cell"], &cw.cell) ||
        !w.contains("phase") || !w["phase"].is_string()) {
      return InvalidArgument("bad waypoint");
    }
    cw.phase = w["phase"].get<std::string>();
    t->waypoints.push_back(cw);
  }
  if (!r["path"].is_array()) return InvalidArgument("bad 'path'");
  for (const auto& c : r["path"]) {
    Cell cell;
    if (!ParseCell(c, &cell)) return InvalidArgument("bad path cell");
    t->path.push_back(cell);
  }
  return Status::Ok();
}

}  // namespace

Status ParseNpy(const std::vector<std::uint8_t>& b, NpyBytes* out) {
  if (b.size() < 10 || std::memcmp(b.data(), "\x93NUMPY", 6) != 0) {
    return InvalidArgument("not a .npy array (bad magic)");
  }
  const int major = b[6];
  std::size_t hlen, hstart;
  if (major == 1) {
    hlen = Le(&b[8], 2);
    hstart = 10;
  } else if ((major == 2 || major == 3) && b.size() >= 12) {
    hlen = Le(&b[8], 4);
    hstart = 12;
  } else {
    return InvalidArgument(".npy format version " + std::to_string(major) + " is not supported");
  }
  if (hstart + hlen > b.size()) return InvalidArgument(".npy header is truncated");
  const std::string h(reinterpret_cast<const char*>(&b[hstart]), hlen);
  auto value_of = [&](const std::string& key) -> std::string {
    const std::size_t k = h.find("'" + key + "'");
    if (k == std::string::npos) return "";
    const std::size_t colon = h.find(':', k);
    if (colon == std::string::npos) return "";
    std::size_t v = h.find_first_not_of(' ', colon + 1);
    if (v == std::string::npos) return "";
    if (h[v] == '(') return h.substr(v, h.find(')', v) - v + 1);
    if (h[v] == '\'') return h.substr(v + 1, h.find('\'', v + 1) - v - 1);
    return h.substr(v, h.find_first_of(",}", v) - v);
  };
  const std::string descr = value_of("descr");
  if (descr != "|b1" && descr != "|u1" && descr != "|i1") {
    return InvalidArgument(".npy dtype '" + descr + "' is not a 1-byte bool/int array");
  }
  if (value_of("fortran_order") != "False") return InvalidArgument(".npy array is not C-ordered");
  const std::string shape = value_of("shape");
  if (shape.size() < 2 || shape.front() != '(') return InvalidArgument(".npy header has no shape");
  out->shape.clear();
  std::uint64_t count = 1;
  for (std::size_t i = 1; i < shape.size();) {
    const std::size_t j = shape.find_first_of(",)", i);
    const std::string tok = shape.substr(i, j - i);
    if (tok.find_first_not_of(' ') != std::string::npos) {
      char* end = nullptr;
      const long long d = std::strtoll(tok.c_str(), &end, 10);
      if (d < 0 || end == tok.c_str()) return InvalidArgument(".npy shape is malformed: " + shape);
      out->shape.push_back(d);
      count *= static_cast<std::uint64_t>(d);
    }
    if (j == std::string::npos || shape[j] == ')') break;
    i = j + 1;
  }
  const std::size_t data = hstart + hlen;
  if (b.size() - data != count) {
    return InvalidArgument(".npy data has " + std::to_string(b.size() - data) + " bytes, shape " +
                           shape + " needs " + std::to_string(count));
  }
  out->data.assign(b.begin() + data, b.end());
  return Status::Ok();
}

Status ReadNpzMember(const std::string& npz_path, const std::string& name, NpyBytes* out) {
  std::vector<std::uint8_t> z;
  if (!ReadFile(npz_path, &z)) return NotFound(npz_path + " does not exist or cannot be read");
  std::vector<ZipEntry> entries;
  Status s = ListZip(z, npz_path, &entries);
  if (!s.ok()) return s;
  for (const ZipEntry& e : entries) {
    if (e.name != name) continue;
    std::vector<std::uint8_t> member;
    s = ExtractZipMember(z, e, npz_path, &member);
    if (!s.ok()) return s;
    s = ParseNpy(member, out);
    return s.ok() ? s : InvalidArgument(npz_path + "/" + name + ": " + s.message());
  }
  return NotFound(npz_path + " has no member " + name);
}

Status LoadEvalCorpus(const std::string& dir, const std::string& split, EvalCorpus* corpus) {
  if (split != "train" && split != "val" && split != "all") {
    return InvalidArgument("split must be train, val or all, got '" + split + "'");
  }
  *corpus = EvalCorpus();
  const std::string manifest_path = dir + "/manifest.json";
  std::vector<std::uint8_t> bytes;
  if (!ReadFile(manifest_path, &bytes)) return NotFound(dir + " is not a corpus: no manifest.json");
  corpus->manifest = nlohmann::json::parse(bytes.begin(), bytes.end(), nullptr, false);
  if (corpus->manifest.is_discarded()) return InvalidArgument(manifest_path + " is not valid JSON");
  if (!corpus->manifest.is_object() || corpus->manifest.value("format", "") != "pathformer-corpus") {
    return InvalidArgument(manifest_path + " is not a PathFormer corpus manifest");
  }
  std::string err;
  if (!corpus->manifest.contains("lattice") ||
      !ParseLatticeSpec(corpus->manifest["lattice"].dump(), &corpus->lattice, &err)) {
    return InvalidArgument(manifest_path + " has no usable lattice spec: " + err);
  }
  const LatticeSpec& L = corpus->lattice;

  NpyBytes free;
  Status s = ReadNpzMember(dir + "/scenes.npz", "free.npy", &free);
  if (!s.ok()) return s;
  if (free.shape.size() != 4 || free.shape[1] != L.sx() || free.shape[2] != L.sy() ||
      free.shape[3] != L.sz()) {
    return InvalidArgument(dir + "/scenes.npz: free.npy is not [S, " + std::to_string(L.sx()) +
                           ", " + std::to_string(L.sy()) + ", " + std::to_string(L.sz()) + "]");
  }
  const std::size_t cells = L.num_cells();
  corpus->free.resize(free.shape[0]);
  for (std::int64_t sc = 0; sc < free.shape[0]; ++sc) {
    auto begin = free.data.begin() + sc * cells;
    corpus->free[sc].assign(begin, begin + cells);
    for (auto& v : corpus->free[sc]) v = v ? 1 : 0;
  }

  const std::string traj_path = dir + "/trajectories.jsonl";
  std::ifstream in(traj_path);
  if (!in) return NotFound(traj_path + " does not exist or cannot be read");
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json r = nlohmann::json::parse(line, nullptr, false);
    CorpusTrajectory t;
    s = r.is_discarded() ? InvalidArgument("not valid JSON") : ParseTrajectory(r, &t);
    if (!s.ok()) return InvalidArgument(traj_path + ":" + std::to_string(line_no) + ": " + s.message());
    if (t.scene >= static_cast<int>(corpus->free.size())) {
      return InvalidArgument(traj_path + ":" + std::to_string(line_no) + ": scene " +
                             std::to_string(t.scene) + " is not in scenes.npz");
    }
    if (split == "all" || t.split == split) corpus->trajectories.push_back(std::move(t));
  }

  std::ifstream sj(dir + "/scenes.jsonl");
  while (sj && std::getline(sj, line)) {
    nlohmann::json r = nlohmann::json::parse(line, nullptr, false);
    if (r.is_object() && r.contains("scene") && r["scene"].is_number_integer() &&
        r.contains("density") && r["density"].is_string()) {
      corpus->density[r["scene"].get<int>()] = r["density"].get<std::string>();
    }
  }
  return Status::Ok();
}

}  // namespace pathformer

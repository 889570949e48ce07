// Reads tests/data/phrasings.tsv: one row per phrasing with its split and expected parse.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pathformer/tasks/instruction.h"

namespace pathformer {

struct PhrasingRow {
  int line = 0;
  std::string split;     // "tune" | "heldout"
  std::string text;
  std::string expected;  // DescribeInstruction() output, or "ERR [substring]"
};

inline std::vector<PhrasingRow> ReadPhrasings(const std::string& path) {
  std::vector<PhrasingRow> rows;
  std::ifstream in(path);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#' || line.rfind("split\t", 0) == 0) continue;
    const size_t a = line.find('\t');
    const size_t b = a == std::string::npos ? a : line.find('\t', a + 1);
    if (b == std::string::npos) continue;
    rows.push_back({n, line.substr(0, a), line.substr(a + 1, b - a - 1), line.substr(b + 1)});
  }
  return rows;
}

// What the parser made of `text`, in the table's notation.
inline std::string ParseForTable(const std::string& text, std::string* error) {
  Instruction ins;
  Status s = ParseInstruction(text, &ins);
  if (!s.ok()) {
    *error = s.message();
    return "ERR";
  }
  error->clear();
  return DescribeInstruction(ins);
}

// A row passes when the parse matches, or when an error is expected and one came back whose
// message contains the expected substring (case-insensitive).
inline bool RowPasses(const PhrasingRow& row, std::string* got) {
  std::string err;
  *got = ParseForTable(row.text, &err);
  if (row.expected.rfind("ERR", 0) == 0) {
    if (*got != "ERR") return false;
    std::string want = row.expected.size() > 4 ? row.expected.substr(4) : "";
    auto lower = [](std::string s) {
      for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      return s;
    };
    *got = "ERR " + err;
    return lower(err).find(lower(want)) != std::string::npos;
  }
  return *got == row.expected;
}

}  // namespace pathformer

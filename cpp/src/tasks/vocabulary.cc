#include "pathformer/tasks/vocabulary.h"

#include <cctype>
#include <cmath>
#include <cstdlib>

#include "pathformer/tasks/scene_labels.h"

namespace pathformer {
namespace {

// Synonyms of the scene classes. A class's own name is added from kSceneLabels (Synonyms()).
// "box" is absent: it is the class box, or the container after in / into / inside / to.
constexpr Synonym kExtraSynonyms[] = {
    {"phone", "smartphone"},      {"cellphone", "smartphone"},   {"cell phone", "smartphone"},
    {"mobile", "smartphone"},     {"mobile phone", "smartphone"}, {"smart phone", "smartphone"},
    {"telephone", "smartphone"},  {"bin", "container"},          {"tray", "container"},
    {"basket", "container"},      {"tub", "container"},          {"crate", "container"},
    {"mug", "cup"},               {"teacup", "cup"},             {"coffee cup", "cup"},
    {"coffee mug", "cup"},        {"tin", "can"},                {"soda can", "can"},
    {"tin can", "can"},           {"drink can", "can"},          {"block", "cube"},
    {"brick", "cube"},            {"notebook", "book"},          {"carton", "box"},
    {"package", "box"},           {"parcel", "box"},             {"water bottle", "bottle"},
    {"flask", "bottle"},          {"cereal box", "cereal"},      {"cereal packet", "cereal"},
    {"cutting board", "board"},   {"chopping board", "board"},   {"table", "table"},
    {"desk", "table"},            {"tabletop", "table"},
};

struct Word {
  const char* word;
  const char* canonical;
};
constexpr Word kColours[] = {
    {"red", "red"},       {"orange", "orange"}, {"yellow", "yellow"}, {"green", "green"},
    {"blue", "blue"},     {"purple", "purple"}, {"violet", "purple"}, {"pink", "pink"},
    {"brown", "brown"},   {"black", "black"},   {"white", "white"},   {"grey", "grey"},
    {"gray", "grey"},     {"silver", "grey"},
};

std::vector<std::string> SplitWords(const std::string& phrase) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < phrase.size()) {
    const size_t j = phrase.find(' ', i);
    out.push_back(phrase.substr(i, j == std::string::npos ? std::string::npos : j - i));
    if (j == std::string::npos) break;
    i = j + 1;
  }
  return out;
}

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

}  // namespace

const std::vector<Synonym>& Synonyms() {
  static const std::vector<Synonym> all = [] {
    std::vector<Synonym> v;
    for (const SceneLabel& l : kSceneLabels) v.push_back({l.label, l.label});
    for (const Synonym& s : kExtraSynonyms) v.push_back(s);
    return v;
  }();
  return all;
}

std::vector<std::string> Tokenize(std::string_view text) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (cur.empty()) return;
    // "200mm" / "0.2m" / "-23cm": a number with its unit attached.
    size_t k = 0;
    while (k < cur.size() && (IsDigit(cur[k]) || cur[k] == '.' || cur[k] == '-' || cur[k] == '+')) ++k;
    if (k > 0 && k < cur.size() && IsDigit(cur[k - 1]) && UnitToMetres(cur.substr(k)) > 0) {
      out.push_back(cur.substr(0, k));
      out.push_back(cur.substr(k));
    } else {
      out.push_back(cur);
    }
    cur.clear();
  };
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(text[i])));
    if (c == '.') {
      // A decimal point sits before a digit ("0.5", ".5"); anything else ends a sentence.
      const bool decimal = i + 1 < text.size() && IsDigit(text[i + 1]);
      if (decimal) {
        cur += c;
        continue;
      }
      flush();
      out.push_back(".");
    } else if (c == ',' || c == ';' || c == '>') {
      flush();
      out.push_back(std::string(1, c));
    } else if (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '(' || c == ')' || c == '=' ||
               c == ':' || c == '!' || c == '?' || c == '"' || c == '[' || c == ']') {
      flush();
    } else {
      cur += c;
    }
  }
  flush();
  return out;
}

std::string MatchNoun(const std::vector<std::string>& words, size_t i, bool container_sense, size_t* n) {
  *n = 0;
  if (i >= words.size()) return "";
  std::string best;
  for (const Synonym& s : Synonyms()) {
    const std::vector<std::string> parts = SplitWords(s.phrase);
    if (parts.size() <= *n || i + parts.size() > words.size()) continue;
    bool match = true;
    for (size_t k = 0; k < parts.size() && match; ++k) match = words[i + k] == parts[k];
    if (!match) continue;
    *n = parts.size();
    best = s.label;
  }
  if (container_sense && best == "box" && *n == 1) best = "container";
  return best;
}

bool IsKnownNoun(const std::string& word) {
  for (const Synonym& s : Synonyms()) {
    for (const std::string& p : SplitWords(s.phrase))
      if (p == word) return true;
  }
  return false;
}

std::string CanonicalColour(const std::string& word) {
  std::string lower;
  for (char c : word) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const Word& w : kColours)
    if (lower == w.word) return w.canonical;
  return "";
}

SizeWord SizeOf(const std::string& w) {
  if (w == "small" || w == "smaller" || w == "smallest" || w == "little" || w == "tiny") return SizeWord::kSmall;
  if (w == "big" || w == "bigger" || w == "biggest" || w == "large" || w == "larger" || w == "largest" ||
      w == "huge")
    return SizeWord::kLarge;
  if (w == "tall" || w == "taller" || w == "tallest" || w == "high") return SizeWord::kTall;
  if (w == "short" || w == "shorter" || w == "shortest" || w == "low" || w == "flat") return SizeWord::kShort;
  return SizeWord::kNone;
}

const char* SizeName(SizeWord s) {
  switch (s) {
    case SizeWord::kSmall: return "small";
    case SizeWord::kLarge: return "large";
    case SizeWord::kTall: return "tall";
    case SizeWord::kShort: return "short";
    case SizeWord::kNone: break;
  }
  return "";
}

double UnitToMetres(const std::string& w) {
  if (w == "mm" || w == "millimetre" || w == "millimetres" || w == "millimeter" || w == "millimeters") return 1e-3;
  if (w == "cm" || w == "centimetre" || w == "centimetres" || w == "centimeter" || w == "centimeters") return 1e-2;
  if (w == "m" || w == "metre" || w == "metres" || w == "meter" || w == "meters") return 1.0;
  return 0.0;
}

bool ParseDecimal(const std::string& w, double* value) {
  if (w.empty() || w.size() > 32) return false;
  size_t i = (w[0] == '-' || w[0] == '+') ? 1 : 0;
  bool digits = false, dot = false, exp = false;
  for (; i < w.size(); ++i) {
    const char c = w[i];
    if (IsDigit(c)) {
      digits = true;
    } else if (c == '.' && !dot && !exp) {
      dot = true;
    } else if ((c == 'e' || c == 'E') && digits && !exp) {
      exp = true;
      digits = false;
      if (i + 1 < w.size() && (w[i + 1] == '-' || w[i + 1] == '+')) ++i;
    } else {
      return false;
    }
  }
  if (!digits) return false;
  const double v = std::strtod(w.c_str(), nullptr);
  if (!std::isfinite(v)) return false;
  *value = v;
  return true;
}

int OrdinalOf(const std::string& w) {
  static const char* const kWords[] = {"first", "second", "third", "fourth", "fifth",
                                       "sixth", "seventh", "eighth", "ninth", "tenth"};
  static const char* const kShort[] = {"1st", "2nd", "3rd", "4th", "5th", "6th", "7th", "8th", "9th", "10th"};
  for (int i = 0; i < 10; ++i)
    if (w == kWords[i] || w == kShort[i]) return i + 1;
  if (w == "last") return -1;
  return 0;
}

}  // namespace pathformer

// The instruction parser's words: object nouns and their synonyms (onto the scene generator's
// classes, pathformer/tasks/scene_labels.h), colour and size words, length units, and the
// tokenizer. Pure text; no grounding here.
//
// Invariant: every synonym maps onto a label of kSceneLabels (or "table"); a label itself is its
// own synonym, so a class added to scenes.CATALOGUE is understood by its name at once.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace pathformer {

enum class SizeWord { kNone, kSmall, kLarge, kTall, kShort };

// Lower-cased words and punctuation tokens. "200mm" -> "200" "mm"; "x=200" -> "x" "200";
// "(0.2, -0.2)" -> "0.2" "," "-0.2"; a sentence's full stop is its own token "." while a decimal
// point stays in its number. Separators kept as tokens: ',' '.' ';' '>'.
std::vector<std::string> Tokenize(std::string_view text);

// The scene label a noun phrase of `n` words starting at words[i] names, or "" if none;
// `n` is set to how many words matched (longest match first: "cereal box" before "box").
// `container_sense`: "box" means the container (after in / into / inside / to), not the class box.
std::string MatchNoun(const std::vector<std::string>& words, size_t i, bool container_sense, size_t* n);

// Canonical colour ("gray" -> "grey", "violet" -> "purple"), or "" when `word` is no colour.
std::string CanonicalColour(const std::string& word);

// Size word ("big" -> kLarge, "tiny" -> kSmall, "tallest" -> kTall), kNone otherwise.
SizeWord SizeOf(const std::string& word);
const char* SizeName(SizeWord s);

// Metres per unit for a length unit ("mm", "cm", "m", "millimetres", "meter" ...); 0 if none.
double UnitToMetres(const std::string& word);

// A finite decimal number (no words, no hex, no inf / nan).
bool ParseDecimal(const std::string& word, double* value);

// Ordinal words: "first" / "1st" -> 1 ... "tenth" -> 10, "last" -> -1; 0 when none.
int OrdinalOf(const std::string& word);

// True for the words a scene label may be known by (used to tell an unknown adjective before a
// known noun, "the shiny cup", from an unknown object, "the banana").
bool IsKnownNoun(const std::string& word);

// Every (synonym, label) pair, for tests and docs.
struct Synonym {
  const char* phrase;
  const char* label;
};
const std::vector<Synonym>& Synonyms();

}  // namespace pathformer

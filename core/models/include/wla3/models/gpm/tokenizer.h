// A word-level instruction tokenizer over the simulator's instruction vocabulary
// (DESIGN.md §6: the VLM is trained from scratch, so its vocabulary is the words the
// training data's instructions use). Words are lower-cased runs of letters and digits;
// everything else separates words. Id 0 pads, id 1 is the unknown token, words follow
// in sorted order, so the same instruction set always gives the same ids.
//
//   Tokenizer tok = Tokenizer::Build({"place the eraser on the shelf", ...});
//   std::vector<int64_t> ids = tok.Encode("Place the stapler on the shelf.", 16);
//   // "stapler" is unknown to this vocabulary: kUnknownId; the rest are known words.
//
// The vocabulary travels with the checkpoints as one line (Serialize/Parse).
// Thread-safety: immutable after construction.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::models::gpm {

class Tokenizer {
 public:
  static constexpr int64_t kPadId = 0;
  static constexpr int64_t kUnknownId = 1;

  Tokenizer() = default;
  // Every word of every instruction.
  static Tokenizer Build(const std::vector<std::string>& instructions);
  // The lower-cased words of `text` in order.
  static std::vector<std::string> Split(const std::string& text);

  // Exactly `max_words` ids: the first max_words words (unknown ones as kUnknownId),
  // then kPadId. REQUIRES: max_words >= 1.
  std::vector<int64_t> Encode(const std::string& text, int max_words) const;
  // Pad and unknown included.
  int64_t size() const { return static_cast<int64_t>(words_.size()) + 2; }
  const std::vector<std::string>& words() const { return words_; }

  // Words joined by ','; Parse(Serialize()) gives an equal tokenizer.
  std::string Serialize() const;
  // InvalidArgument when a word is empty or contains a separator character.
  static Expected<Tokenizer> Parse(const std::string& line);

 private:
  std::vector<std::string> words_;
  std::map<std::string, int64_t> ids_;
};

}  // namespace wla3::models::gpm

#include "wla3/models/gpm/tokenizer.h"

#include <algorithm>
#include <cctype>
#include <set>

namespace wla3::models::gpm {
namespace {

bool IsWordChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; }

}  // namespace

std::vector<std::string> Tokenizer::Split(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text) {
    if (IsWordChar(c)) {
      cur.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
    } else if (!cur.empty()) {
      out.push_back(cur);
      cur.clear();
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

Tokenizer Tokenizer::Build(const std::vector<std::string>& instructions) {
  std::set<std::string> words;
  for (const std::string& s : instructions) {
    for (std::string& w : Split(s)) words.insert(std::move(w));
  }
  Tokenizer t;
  t.words_.assign(words.begin(), words.end());
  for (size_t i = 0; i < t.words_.size(); ++i) t.ids_[t.words_[i]] = static_cast<int64_t>(i) + 2;
  return t;
}

std::vector<int64_t> Tokenizer::Encode(const std::string& text, int max_words) const {
  std::vector<int64_t> ids(static_cast<size_t>(std::max(max_words, 1)), kPadId);
  const std::vector<std::string> words = Split(text);
  for (size_t i = 0; i < words.size() && i < ids.size(); ++i) {
    auto it = ids_.find(words[i]);
    ids[i] = it == ids_.end() ? kUnknownId : it->second;
  }
  return ids;
}

std::string Tokenizer::Serialize() const {
  std::string out;
  for (size_t i = 0; i < words_.size(); ++i) {
    if (i > 0) out.push_back(',');
    out += words_[i];
  }
  return out;
}

Expected<Tokenizer> Tokenizer::Parse(const std::string& line) {
  std::vector<std::string> words;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      words.push_back(cur);
      cur.clear();
    } else if (IsWordChar(c)) {
      cur.push_back(c);
    } else {
      return Status::InvalidArgument("tokenizer vocabulary: character '" + std::string(1, c) +
                                     "' is not part of a word");
    }
  }
  if (!line.empty()) words.push_back(cur);
  for (const std::string& w : words) {
    if (w.empty()) return Status::InvalidArgument("tokenizer vocabulary: empty word");
  }
  return Build(words);
}

}  // namespace wla3::models::gpm

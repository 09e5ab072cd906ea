#include "wla3/jobs/stage_schema.h"

#include <cmath>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "wla3/common/check.h"

namespace wla3::jobs {
std::string_view OptionTypeName(OptionType type) {
  switch (type) {
    case OptionType::kInt:
      return "int";
    case OptionType::kFloat:
      return "float";
    case OptionType::kBool:
      return "bool";
    case OptionType::kString:
      return "string";
    case OptionType::kEnum:
      return "enum";
  }
  return "?";
}

std::string OptionValueToString(const OptionValue& v) {
  struct Visitor {
    std::string operator()(int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const {
      std::ostringstream s;
      s << d;
      return s.str();
    }
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(const std::string& s) const { return s; }
  };
  return std::visit(Visitor{}, v);
}

std::string OptionSchema::Rule() const {
  std::ostringstream s;
  switch (type) {
    case OptionType::kInt:
    case OptionType::kFloat:
      if (min && max) {
        s << OptionValueToString(type == OptionType::kInt ? OptionValue{int64_t(*min)}
                                                          : OptionValue{*min})
          << " <= " << name << " <= "
          << OptionValueToString(type == OptionType::kInt ? OptionValue{int64_t(*max)}
                                                          : OptionValue{*max});
      } else if (min) {
        s << name << " >= " << *min;
      } else if (max) {
        s << name << " <= " << *max;
      } else {
        s << "any " << OptionTypeName(type);
      }
      break;
    case OptionType::kEnum:
      s << "one of:";
      for (size_t i = 0; i < choices.size(); ++i) s << (i ? ", " : " ") << choices[i];
      break;
    case OptionType::kBool:
      s << "true or false";
      break;
    case OptionType::kString:
      s << (pattern.empty() ? "any string" : form);
      break;
  }
  return s.str();
}

const OptionValue& OptionSchema::DefaultFor(std::string_view preset) const {
  auto it = preset_defaults.find(std::string(preset));
  return it == preset_defaults.end() ? default_value : it->second;
}

Status OptionSchema::Check(const OptionValue& v) const {
  double num = 0;
  switch (type) {
    case OptionType::kInt:
      if (!std::holds_alternative<int64_t>(v))
        return Status::InvalidArgument(name + " must be an int");
      num = double(std::get<int64_t>(v));
      break;
    case OptionType::kFloat:
      if (std::holds_alternative<int64_t>(v)) {
        num = double(std::get<int64_t>(v));
      } else if (std::holds_alternative<double>(v)) {
        num = std::get<double>(v);
        if (!std::isfinite(num)) return Status::OutOfRange(name + " must be finite");
      } else {
        return Status::InvalidArgument(name + " must be a float");
      }
      break;
    case OptionType::kBool:
      if (!std::holds_alternative<bool>(v))
        return Status::InvalidArgument(name + " must be true or false");
      return Status::Ok();
    case OptionType::kString:
      if (!std::holds_alternative<std::string>(v))
        return Status::InvalidArgument(name + " must be a string");
      if (!pattern.empty() && !std::regex_match(std::get<std::string>(v), std::regex(pattern)))
        return Status::InvalidArgument("'" + std::get<std::string>(v) +
                                       "' is not allowed (rule: " + Rule() + ")");
      return Status::Ok();
    case OptionType::kEnum: {
      const std::string* s = std::get_if<std::string>(&v);
      if (s == nullptr) return Status::InvalidArgument(name + " must be a string");
      for (const auto& c : choices)
        if (c == *s) return Status::Ok();
      return Status::OutOfRange("'" + *s + "' is not allowed (rule: " + Rule() + ")");
    }
  }
  if ((min && num < *min) || (max && num > *max)) {
    return Status::OutOfRange(OptionValueToString(v) + " is out of range (rule: " + Rule() +
                              (unit.empty() ? "" : ", unit: " + unit) + ")");
  }
  return Status::Ok();
}

const OptionSchema* StageSchema::Find(std::string_view option) const {
  for (const auto& o : options)
    if (o.name == option) return &o;
  return nullptr;
}

const std::vector<std::string>& KnownPresets() {
  static const std::vector<std::string> kPresets = {"tiny", "small", "paper"};
  return kPresets;
}

int64_t StageOptions::GetInt(std::string_view name) const {
  auto it = values_.find(std::string(name));
  WLA3_CHECK(it != values_.end()) << "no option " << name;
  const int64_t* v = std::get_if<int64_t>(&it->second);
  WLA3_CHECK(v != nullptr) << "option " << name << " is not an int";
  return *v;
}

double StageOptions::GetFloat(std::string_view name) const {
  auto it = values_.find(std::string(name));
  WLA3_CHECK(it != values_.end()) << "no option " << name;
  if (const int64_t* i = std::get_if<int64_t>(&it->second)) return double(*i);
  const double* v = std::get_if<double>(&it->second);
  WLA3_CHECK(v != nullptr) << "option " << name << " is not a float";
  return *v;
}

bool StageOptions::GetBool(std::string_view name) const {
  auto it = values_.find(std::string(name));
  WLA3_CHECK(it != values_.end()) << "no option " << name;
  const bool* v = std::get_if<bool>(&it->second);
  WLA3_CHECK(v != nullptr) << "option " << name << " is not a bool";
  return *v;
}

const std::string& StageOptions::GetString(std::string_view name) const {
  auto it = values_.find(std::string(name));
  WLA3_CHECK(it != values_.end()) << "no option " << name;
  const std::string* v = std::get_if<std::string>(&it->second);
  WLA3_CHECK(v != nullptr) << "option " << name << " is not a string";
  return *v;
}

std::string StageOptions::ToJson() const {
  nlohmann::json j = nlohmann::json::object();
  // Not a structured binding: clang 14 (the fuzz preset) cannot capture one.
  for (const auto& entry : values_) {
    const std::string& key = entry.first;
    std::visit([&](const auto& x) { j[key] = x; }, entry.second);
  }
  return j.dump();
}

Status StageSchema::CheckRules(const StageOptions& options) const {
  if (!check) return Status::Ok();
  const std::string problem = check(options);
  return problem.empty() ? Status::Ok() : Status::InvalidArgument("stage " + kind + ": " + problem);
}

Expected<StageOptions> StageOptions::FromJson(std::string_view json, const StageSchema& schema) {
  nlohmann::json j = nlohmann::json::parse(json, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) return Status::InvalidArgument("stage options are not a JSON object");
  StageOptions out;
  for (const auto& o : schema.options) {
    auto it = j.find(o.name);
    if (it == j.end()) {
      out.Set(o.name, o.default_value);
      continue;
    }
    OptionValue v;
    if (it->is_boolean()) {
      v = it->get<bool>();
    } else if (it->is_number_integer()) {
      v = it->get<int64_t>();
    } else if (it->is_number()) {
      v = it->get<double>();
    } else if (it->is_string()) {
      v = it->get<std::string>();
    } else {
      return Status::InvalidArgument("stage " + schema.kind + ": option " + o.name +
                                     " has an unsupported JSON type");
    }
    if (o.type == OptionType::kFloat && std::holds_alternative<int64_t>(v))
      v = double(std::get<int64_t>(v));
    Status s = o.Check(v);
    if (!s.ok()) return s.WithContext("stage " + schema.kind + ": option " + o.name);
    out.Set(o.name, std::move(v));
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (schema.Find(it.key()) == nullptr)
      return Status::InvalidArgument("stage " + schema.kind + ": unknown option " + it.key());
  }
  WLA3_RETURN_IF_ERROR(schema.CheckRules(out));
  return out;
}

}  // namespace wla3::jobs

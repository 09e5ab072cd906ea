// The names of the robot-facing topics (docs/topics.md "Robot topics"), written once for
// every program that speaks them: the robot client and the scripted expert
// (clients/g1sim), the policy service (services/policy). Their types are in robot.idl
// and policy.idl beside this folder; the `rt/` prefix is ROS 2's for topics.
//
// Namespaces (docs/topics.md "One topic per robot: namespaces"): a robot's own topics
// (observations, action chunks, episode results) may live under a ROS 2 namespace,
// "rt/wla3/observations" in namespace "lab/g1a" being "rt/lab/g1a/wla3/observations",
// which a ROS 2 node in namespace /lab/g1a calls wla3/observations. The empty namespace
// ("" or "/") is the shared topics below. The service's own topics (policy status, chunk
// timing) are never namespaced.
#pragma once

#include <string>
#include <string_view>

namespace wla3::idl {

inline constexpr char kObservationTopic[] = "rt/wla3/observations";       // robot.idl
inline constexpr char kActionChunkTopic[] = "rt/wla3/action_chunks";      // robot.idl
inline constexpr char kEpisodeResultTopic[] = "rt/wla3/episode_results";  // robot.idl
inline constexpr char kPolicyStatusTopic[] = "rt/wla3/policy_status";     // policy.idl
inline constexpr char kChunkTimingTopic[] = "rt/wla3/chunk_timing";       // policy.idl
// The robot's own topics, the ones a namespace applies to.
inline constexpr const char* kNamespacedTopics[] = {kObservationTopic, kActionChunkTopic,
                                                    kEpisodeResultTopic};

// Why `ns` is not a ROS 2 namespace, or "" when it is: tokens of [A-Za-z0-9_] that do
// not start with a digit, separated by single '/', one optional leading '/', no
// trailing '/' (except "/" itself), at most 200 characters.
inline std::string NamespaceProblem(std::string_view ns) {
  if (ns.size() > 200) return "longer than 200 characters";
  if (!ns.empty() && ns.front() == '/') ns.remove_prefix(1);
  if (ns.empty()) return "";
  if (ns.back() == '/') return "ends with '/'";
  bool token_start = true;
  for (const char c : ns) {
    if (c == '/') {
      if (token_start) return "has an empty token ('//')";
      token_start = true;
      continue;
    }
    const bool digit = c >= '0' && c <= '9';
    const bool word = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || digit;
    if (!word) return std::string("has '") + c + "' (tokens are letters, digits and '_')";
    if (token_start && digit) return "has a token starting with a digit";
    token_start = false;
  }
  return "";
}

// `ns` without its leading '/': "/lab/g1a" -> "lab/g1a", "/" -> "".
// REQUIRES: NamespaceProblem(ns).empty().
inline std::string NormalNamespace(std::string_view ns) {
  if (!ns.empty() && ns.front() == '/') ns.remove_prefix(1);
  return std::string(ns);
}

// `topic` (one of the constants above, "rt/wla3/...") under namespace `ns`.
// REQUIRES: NamespaceProblem(ns).empty(), or ns "*" (AnyNamespaceTopic's pattern).
inline std::string NamespacedTopic(std::string_view ns, std::string_view topic) {
  const std::string n = NormalNamespace(ns);
  if (n.empty()) return std::string(topic);
  return "rt/" + n + "/" + std::string(topic.substr(3));  // topic.substr(3): "wla3/..."
}

// `topic` under every namespace, as the fnmatch pattern of DDS Security permissions
// ("rt/*/wla3/observations"; their '*' spans '/').
inline std::string AnyNamespaceTopic(std::string_view topic) { return NamespacedTopic("*", topic); }

// The shared topic a namespaced name stands for ("rt/lab/g1a/wla3/action_chunks" ->
// kActionChunkTopic), or "" when `name` is not one of kNamespacedTopics under a valid,
// non-empty namespace.
inline std::string BaseOfNamespacedTopic(std::string_view name) {
  const size_t at = name.rfind("/wla3/");
  if (name.substr(0, 3) != "rt/" || at == std::string_view::npos || at <= 3) return "";
  const std::string base = "rt" + std::string(name.substr(at));
  if (!NamespaceProblem(name.substr(3, at - 3)).empty()) return "";
  for (const char* t : kNamespacedTopics)
    if (base == t) return base;
  return "";
}

// "/" for the shared topics, else "/" + the namespace: how logs and status name it.
inline std::string NamespaceLabel(std::string_view ns) { return "/" + NormalNamespace(ns); }

}  // namespace wla3::idl

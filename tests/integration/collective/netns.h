// Network namespaces as stand-in hosts: N namespaces joined by a bridge in an extra
// namespace, addresses 10.231.<subnet>.<i+1>/24, optional tc shaping, commands run in a
// member's namespace (fault tests: nftables drops, tc netem). Everything is
// created by the test itself and removed by the destructor.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace wla3::testing {

class NetNamespaces {
 public:
  // `rate` e.g. "1gbit" shapes every member's link (tbf, both directions); empty: none.
  NetNamespaces(int n, const std::string& rate = "") {
    const int pid = static_cast<int>(getpid());
    tag_ = "wla3c" + std::to_string(pid % 100000);
    subnet_ = 1 + pid % 250;
    bridge_ns_ = tag_ + "b";
    if (!Run("ip netns add " + bridge_ns_)) {
      error_ =
          "cannot create network namespaces (ip netns add failed: not root, or no CAP_SYS_ADMIN)";
      return;
    }
    created_.push_back(bridge_ns_);
    bool ok = Run(In(bridge_ns_) + "ip link add br0 type bridge") &&
              Run(In(bridge_ns_) + "ip link set br0 up") &&
              Run(In(bridge_ns_) + "ip link set lo up");
    for (int i = 0; i < n && ok; ++i) {
      const std::string ns = tag_ + std::to_string(i);
      const std::string v = "v" + tag_ + std::to_string(i), p = "p" + tag_ + std::to_string(i);
      ok = Run("ip netns add " + ns);
      if (!ok) break;
      created_.push_back(ns);
      ok = Run("ip link add " + v + " type veth peer name " + p) &&
           Run("ip link set " + v + " netns " + ns) &&
           Run("ip link set " + p + " netns " + bridge_ns_) &&
           Run(In(bridge_ns_) + "ip link set " + p + " master br0") &&
           Run(In(bridge_ns_) + "ip link set " + p + " up") &&
           Run(In(ns) + "ip addr add " + Address(i) + "/24 dev " + v) &&
           Run(In(ns) + "ip link set " + v + " up") && Run(In(ns) + "ip link set lo up") &&
           // Multicast discovery leaves through the veth.
           Run(In(ns) + "ip route add 224.0.0.0/4 dev " + v);
      if (ok && !rate.empty()) {
        const std::string tbf = " root tbf rate " + rate + " burst 512kb latency 100ms";
        ok = Run(In(ns) + "tc qdisc add dev " + v + tbf) &&
             Run(In(bridge_ns_) + "tc qdisc add dev " + p + tbf);
      }
      names_.push_back(ns);
    }
    if (!ok) error_ = "setting up network namespaces failed (ip/tc)";
  }
  ~NetNamespaces() {
    for (const auto& ns : created_) Run("ip netns del " + ns);
  }

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& name(int i) const { return names_[i]; }
  std::string Address(int i) const {
    return "10.231." + std::to_string(subnet_) + "." + std::to_string(i + 1);
  }
  std::vector<std::string> Prefix(int i) const { return {"ip", "netns", "exec", names_[i]}; }
  // Member i's end of its link (a veth in its namespace), for tc and nftables.
  std::string Link(int i) const { return "v" + tag_ + std::to_string(i); }
  // Runs the shell command `cmd` in member i's namespace; true when it exits 0. With
  // `output`, its stdout and stderr go there (else nowhere).
  bool Exec(int i, const std::string& cmd, std::string* output = nullptr) const {
    const std::string full = In(names_[i]) + cmd;
    if (!output) return Run(full);
    output->clear();
    FILE* f = ::popen((full + " 2>&1").c_str(), "r");
    if (!f) return false;
    char buf[512];
    while (size_t n = std::fread(buf, 1, sizeof buf, f)) output->append(buf, n);
    return ::pclose(f) == 0;
  }

 private:
  static bool Run(const std::string& cmd) {
    return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0;
  }
  static std::string In(const std::string& ns) { return "ip netns exec " + ns + " "; }

  std::string tag_, bridge_ns_, error_;
  int subnet_ = 1;
  std::vector<std::string> names_, created_;
};

}  // namespace wla3::testing

# wla3_http: the read-only HTTP endpoints (the coordinator's dashboard and JSON API, the
# Prometheus /metrics of the coordinator and the policy service) over Debian's
# cpp-httplib, and the Prometheus text-format writer. Links no DDS, tensor or model code.
find_package(PkgConfig REQUIRED)
# GLOBAL: the tests use its client too.
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
wla3_library(wla3_http
  SOURCES src/server.cc src/prometheus.cc
  PUBLIC_LIBS wla3_common
  PRIVATE_LIBS PkgConfig::CPPHTTPLIB)

# The HTTP endpoint on loopback (real sockets, cpp-httplib's client) and the Prometheus
# text writer.
wla3_unit_test(wla3_http_test
  SOURCES server_test.cc prometheus_test.cc
  LIBS wla3_http PkgConfig::CPPHTTPLIB)

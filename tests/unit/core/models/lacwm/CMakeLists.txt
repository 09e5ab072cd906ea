# LAC-WM: condition modes, loss terms, block-causal conditioning, frozen encoder.
wla3_unit_test(lacwm_test
  SOURCES lacwm_test.cc
  LIBS wla3_models
  TIMEOUT 60)

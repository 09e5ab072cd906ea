wla3_unit_test(nn_test
  SOURCES parameter_arena_test.cc layers_test.cc optimizer_test.cc checkpoint_test.cc
          reference_model_test.cc
  LIBS wla3_nn)

wla3_unit_test(models_test
  SOURCES frame_crop_test.cc wlam/losses_test.cc wlam/dropout_test.cc wlam/model_test.cc
  LIBS wla3_models)

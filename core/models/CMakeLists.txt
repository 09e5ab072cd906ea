# wla3_models: the paper's models over core/nn (DESIGN.md §6): wlam/ now; lacwm/ and
# gpm/ are added as folders under src/ and include/wla3/models/ (picked up by the glob).
# Models know no DDS: tensor <- nn <- models <- stages.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc video)
file(GLOB_RECURSE wla3_models_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
wla3_library(wla3_models
  SOURCES ${wla3_models_sources}
  PUBLIC_LIBS wla3_nn wla3_tensor wla3_catalogue wla3_common
  PRIVATE_LIBS ${OpenCV_LIBS})
# OpenCV stays inside src/ (flow.cc); its include path is private.
target_include_directories(wla3_models SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

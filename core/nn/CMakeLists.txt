# wla3_nn: layers, convolutions, the flat parameter arena, AdamW + schedule + EMA, checkpoints.
wla3_library(wla3_nn
  SOURCES
    src/parameter_arena.cc src/layers.cc src/attention.cc src/embedding.cc
    src/conv.cc src/optimizer.cc src/checkpoint.cc
  PUBLIC_LIBS wla3_tensor wla3_common)
# The optimiser's update loop runs over every parameter each step.
target_compile_options(wla3_nn PRIVATE -O3)

# wla3_catalogue: the facts about embodiments that several programs need (names, camera
# slots, the G1's joint ranges), as pure data: no MuJoCo, no DDS, no models. The
# simulator builds its arms from it, the models index by it, the policy service checks
# chunks against it.
wla3_library(wla3_catalogue
  SOURCES src/embodiment.cc)

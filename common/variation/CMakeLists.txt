# Variation both sides run: ES noise and Iso+LineDD children from their few numbers, and a
# candidate rebuilt from its recipe. The master's emitters and batches vary with it, the
# workers rebuild units' candidates with it, bit for bit the same.
add_library(qdfleet_variation STATIC
  es_noise.cc
  child_recipe.cc
)
target_link_libraries(qdfleet_variation PUBLIC qdfleet_common)

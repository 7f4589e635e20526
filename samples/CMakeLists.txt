# Samples: programs that use libplanet the way an engine would.
add_subdirectory(planet-view)

# hardware/: the link to the rig. protocol/ is the library a lab links into
# its own driver (no numerics); sim/ the simulated rig; rig/ and relay/ the
# code of the `pneuma rig` and `pneuma relay` processes (not installed).
add_subdirectory(protocol)
add_subdirectory(sim)
add_subdirectory(rig)
add_subdirectory(relay)

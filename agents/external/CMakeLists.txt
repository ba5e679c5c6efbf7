# Agents outside this process: protocol children (any language) and dlopen'ed C++ plugins,
# plus the stored registrations file. Separate from eh_agents so the built-ins need no libdl.
add_library(eh_agents_external STATIC external_agent.cc fingerprint.cc plugin.cc registrations.cc)
target_link_libraries(eh_agents_external PUBLIC eh_agents eh_protocol ${CMAKE_DL_LIBS})
evalharness_warnings(eh_agents_external)

# Warnings for the project's own targets only (third-party headers are included as SYSTEM).
function(evalharness_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Wcast-align -Woverloaded-virtual
                                           -Wnull-dereference -Wformat=2)
  if(EVALHARNESS_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

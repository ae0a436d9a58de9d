# Links the static archives (lib*.a) that Debian's -dev packages ship beside
# the shared libraries, for gRPC, upb, address_sorting, protobuf, abseil,
# c-ares, re2, OpenSSL, zlib and SQLite: every imported target of the calling
# directory whose library has a .a sibling of an allowed name links that
# instead. TBB (Debian ships no libtbb.a), libstdc++ and glibc stay shared.
#
# Why: with ~60 shared libraries the dynamic loader resolves ~27 000 symbol
# relocations at every start (libgrpc alone 12 000), most of the ~10 ms of CPU
# an mmrl process spent before main. Static, `mmrl --help` takes 1.6 ms of CPU
# instead of 8.1 (`perf stat -r 30`); a run-sweep or a test process starts that
# much sooner. MMRL_STATIC_DEPS=OFF links the shared libraries as before.

# Libraries by file name (without lib and .so): what may be taken static.
set(mmrl_static_names
    "grpc\\+\\+|grpc|gpr|upb|address_sorting|protobuf|absl_[a-z0-9_]+|cares|re2|ssl|crypto|z|sqlite3")

function(mmrl_use_static_archives)
  find_library(MMRL_RE2_ARCHIVE NAMES libre2.a)
  get_directory_property(targets IMPORTED_TARGETS)
  set(taken 0)
  foreach(target IN LISTS targets)
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "INTERFACE_LIBRARY")
      # re2's pkg-config target names the library as -lre2.
      get_target_property(libs ${target} INTERFACE_LINK_LIBRARIES)
      if(libs AND "-lre2" IN_LIST libs AND MMRL_RE2_ARCHIVE)
        list(TRANSFORM libs REPLACE "^-lre2$" "${MMRL_RE2_ARCHIVE}")
        set_target_properties(${target} PROPERTIES INTERFACE_LINK_LIBRARIES "${libs}")
        math(EXPR taken "${taken} + 1")
      endif()
      continue()
    endif()
    if(NOT type MATCHES "^(SHARED|UNKNOWN)_LIBRARY$")
      continue()
    endif()
    foreach(property IMPORTED_LOCATION IMPORTED_LOCATION_NONE IMPORTED_LOCATION_RELEASE
                     IMPORTED_LOCATION_DEBUG)
      get_target_property(location ${target} ${property})
      if(NOT location MATCHES "^(.*)/lib(${mmrl_static_names})\\.so(\\.[0-9.]+)?$")
        continue()
      endif()
      set(archive "${CMAKE_MATCH_1}/lib${CMAKE_MATCH_2}.a")
      if(EXISTS "${archive}")
        set_target_properties(${target} PROPERTIES ${property} "${archive}")
        math(EXPR taken "${taken} + 1")
      endif()
    endforeach()
  endforeach()
  message(STATUS "MMRL_STATIC_DEPS: ${taken} libraries linked from their static archives")
endfunction()

# youbot_glob_sources(OUT dir...): every *.cpp below the given folders (re-globbed at build time,
# so adding a file needs no CMake edit).
function(youbot_glob_sources out)
  set(files)
  foreach(dir IN LISTS ARGN)
    file(GLOB_RECURSE found CONFIGURE_DEPENDS ${dir}/*.cpp)
    list(APPEND files ${found})
  endforeach()
  list(SORT files)
  set(${out} ${files} PARENT_SCOPE)
endfunction()

# youbot_library(NAME ALIAS dir...): a static library of the folders' sources; an empty folder
# still gives a (placeholder) library so that targets can be wired before their code exists.
function(youbot_library name alias)
  youbot_glob_sources(srcs ${ARGN})
  if(NOT srcs)
    set(stub ${CMAKE_CURRENT_BINARY_DIR}/${name}_empty.cpp)
    file(WRITE ${stub} "// no sources yet\n")
    set(srcs ${stub})
  endif()
  add_library(${name} STATIC ${srcs})
  add_library(${alias} ALIAS ${name})
  target_link_libraries(${name} PRIVATE youbot::warnings)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

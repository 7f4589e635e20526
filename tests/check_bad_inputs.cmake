# Test bad_inputs.up_to_date: runs make_bad_inputs (GENERATOR) into OUT and
# fails unless it writes exactly the committed .tif files of COMMITTED.
file(REMOVE_RECURSE ${OUT})
execute_process(COMMAND ${GENERATOR} ${OUT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "make_bad_inputs failed: ${rc}")
endif()
file(GLOB made RELATIVE ${OUT} ${OUT}/*.tif)
file(GLOB committed RELATIVE ${COMMITTED} ${COMMITTED}/*.tif)
if(NOT made STREQUAL committed)
  message(FATAL_ERROR "make_bad_inputs writes ${made}; ${COMMITTED} holds ${committed}")
endif()
foreach(name ${made})
  execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${OUT}/${name} ${COMMITTED}/${name}
                  RESULT_VARIABLE differ)
  if(differ)
    message(FATAL_ERROR "${COMMITTED}/${name} differs from what make_bad_inputs writes: "
                        "run make_bad_inputs ${COMMITTED}")
  endif()
endforeach()
message(STATUS "${COMMITTED}: ${made} up to date")

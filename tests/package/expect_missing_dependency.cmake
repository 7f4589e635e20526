# Configures a project with one dependency made unfindable and checks that
# configure fails with exactly one CMake Error that names the Debian package
# to install (never an error from deep inside a third-party CMake file).
# cmake -DSOURCE=dir -DBINARY=dir -DEXPECT=package [-DARGS=a;b] [-DENV=VAR=value] -P this
file(REMOVE_RECURSE ${BINARY})
set(env_cmd "")
if(ENV)
  set(env_cmd ${CMAKE_COMMAND} -E env ${ENV})
endif()
execute_process(COMMAND ${env_cmd} ${CMAKE_COMMAND} -S ${SOURCE} -B ${BINARY} ${ARGS}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(all "${out}${err}")
if(rc EQUAL 0)
  message(FATAL_ERROR "configure succeeded; it should have failed for want of ${EXPECT}:\n${all}")
endif()
string(REGEX MATCHALL "CMake Error" errors "${all}")
list(LENGTH errors n)
# CMake wraps messages: compare with the line breaks and indents folded.
string(REGEX REPLACE "[ \n]+" " " flat "${all}")
string(FIND "${flat}" "install the Debian 12 package '${EXPECT}'" at)
if(NOT n EQUAL 1 OR at EQUAL -1)
  message(FATAL_ERROR "expected one CMake Error naming '${EXPECT}', got ${n}:\n${all}")
endif()
string(REGEX MATCH "CMake Error[^\n]*\n[^\n]*\n[^\n]*" first "${all}")
message(STATUS "configure failed as it should:\n${first}")

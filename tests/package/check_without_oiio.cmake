# The planet-tile of a build without OpenImageIO and GDAL
# (PLANET_WITH_OPENIMAGEIO=OFF, PLANET_WITH_GDAL=OFF): -DTOOL=planet-tile
# -DETOPO5=... -DMARBLE=... -DWORK=dir. A GeoTIFF and a JPEG build; another
# format gets the one message that says why and leaves nothing behind; the
# program needs no OpenImageIO or GDAL library.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
execute_process(COMMAND ${TOOL} build ${ETOPO5} -o ${WORK}/etopo5 -j 2
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${WORK}/etopo5/manifest.json)
  message(FATAL_ERROR "the GeoTIFF did not build (${rc}): ${err}")
endif()
# JPEG and PNG are read by libjpeg and libpng: the JPEG builds.
execute_process(COMMAND ${TOOL} build ${MARBLE} --global -o ${WORK}/marble --max-level 1
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${WORK}/marble/manifest.json)
  message(FATAL_ERROR "the JPEG did not build (${rc}): ${err}")
endif()
# Another format (a binary PGM) needs OpenImageIO (or GDAL, also left out).
set(pgm ${WORK}/image.pgm)
file(WRITE ${pgm} "P5\n4 4\n255\n@@@@@@@@@@@@@@@@")
execute_process(COMMAND ${TOOL} build ${pgm} --global -o ${WORK}/pgm
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(want "planet-tile: error: '${pgm}': cannot read or write images other than TIFF, JPEG and PNG: this libplanet was built without OpenImageIO (PLANET_WITH_OPENIMAGEIO=OFF); GeoTIFF inputs and pyramids work\n")
if(NOT rc EQUAL 1 OR NOT err STREQUAL want)
  message(FATAL_ERROR "the PGM got exit status ${rc} and:\n${err}\nnot exit status 1 and:\n${want}")
endif()
file(GLOB left ${WORK}/pgm*)
if(left)
  message(FATAL_ERROR "the refused build left ${left}")
endif()
execute_process(COMMAND readelf -d ${TOOL} OUTPUT_VARIABLE dynamic RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR dynamic MATCHES "OpenImageIO|gdal")
  message(FATAL_ERROR "planet-tile without OpenImageIO needs it (${rc}):\n${dynamic}")
endif()

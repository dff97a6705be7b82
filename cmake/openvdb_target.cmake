# OpenVDB::openvdb for drape::io (which links it privately, so users of the installed static
# library need it too). OpenVDB has no package config, and the find module Debian ships with it
# prints debug output and trips over Debian 12's Imath package, all to add dependencies that
# libopenvdb.so already links itself. Its headers need Imath's and Boost's, in the system path, and
# inline code in them calls into Imath (half floats), so users link Imath too.
if(NOT TARGET OpenVDB::openvdb)
  find_path(DRAPE_OPENVDB_INCLUDE_DIR openvdb/openvdb.h REQUIRED)
  find_library(DRAPE_OPENVDB_LIBRARY openvdb REQUIRED)
  find_library(DRAPE_IMATH_LIBRARY NAMES Imath Imath-3_1 REQUIRED)
  add_library(OpenVDB::openvdb UNKNOWN IMPORTED)
  set_target_properties(OpenVDB::openvdb PROPERTIES IMPORTED_LOCATION ${DRAPE_OPENVDB_LIBRARY}
                        INTERFACE_INCLUDE_DIRECTORIES ${DRAPE_OPENVDB_INCLUDE_DIR} INTERFACE_LINK_LIBRARIES "TBB::tbb;${DRAPE_IMATH_LIBRARY}")
endif()

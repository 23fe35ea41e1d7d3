# What `cmake --install` puts in place and the Debian package that scripts/package makes of it
# (docs/consumers.md). Two components: `daemon` (the binary, its systemd unit, the example
# configurations, the documentation) and `lcmtypes` (lcm_types/CMakeLists.txt: the message types
# for consumers in C, C++, Java and Python). One .deb holds both.
include(GNUInstallDirs)

install(TARGETS planepose RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT daemon)
install(FILES config/paper-rig.yaml config/paper-sim.yaml config/hall-example.yaml
              config/README.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/planepose/config COMPONENT daemon)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT daemon)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs COMPONENT daemon)
install(DIRECTORY examples DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT lcmtypes)
# The unit names the binary and the documentation where this prefix puts them (the file in
# config/ names /usr/local, the prefix of a plain `cmake --install`).
install(CODE "
  file(READ \"${PROJECT_SOURCE_DIR}/config/planepose.service\" _unit)
  string(REPLACE \"/usr/local/bin/planepose\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/planepose\" _unit \"\${_unit}\")
  string(REPLACE \"file:///usr/share/doc/planepose/\" \"file://\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DOCDIR}/\" _unit \"\${_unit}\")
  set(_dir \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\")
  message(STATUS \"Installing: \${_dir}/planepose.service\")
  file(MAKE_DIRECTORY \"\${_dir}\")
  file(WRITE \"\${_dir}/planepose.service\" \"\${_unit}\")
" COMPONENT daemon)
# The service user, made by systemd-sysusers (the package's postinst runs it).
install(FILES cmake/debian/planepose.sysusers DESTINATION lib/sysusers.d RENAME planepose.conf
        COMPONENT daemon)

# ---- Debian package (cpack -G DEB; scripts/package) ---------------------------------------------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME planepose)
set(CPACK_PACKAGE_VENDOR "planepose")
set(CPACK_PACKAGE_CONTACT "planepose maintainers <planepose@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "6-DoF pose of a test vehicle from laser spots on two walls, published over LCM")
set(CPACK_PACKAGE_DESCRIPTION
    "The planepose measurement daemon (GigE Vision cameras through Aravis, LCM pose stream at\n\
the cameras' rate), its systemd unit and example configurations, and the message types for\n\
consumers: C++ headers and planepose/client.hpp, a C library, a Java jar, a Python package,\n\
the .lcm files, a CMake package (find_package(planepose_lcmtypes)) and a pkg-config file.")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
# Run-time libraries from the binaries' own links (dpkg-shlibdeps).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# The shlibs file and the ldconfig trigger of libplanepose_lcmtypes_c.
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
# What the consumers' parts need to be used: the LCM headers and pkg-config file (C, C++), the
# LCM jar (Java), a Java runtime for lcm-spy.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "liblcm-dev, liblcm-java, liblcm-bin, pkg-config")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "default-jre, libjchart2d-java")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA "${PROJECT_SOURCE_DIR}/cmake/debian/postinst;${PROJECT_SOURCE_DIR}/cmake/debian/postrm;${PROJECT_SOURCE_DIR}/cmake/debian/triggers")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# Every component in one package.
set(CPACK_DEB_COMPONENT_INSTALL OFF)
include(CPack)

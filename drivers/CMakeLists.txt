# Real hardware behind servo's device interfaces (docs/ARCHITECTURE.md §3): ABB EGM over
# UDP (protobuf), a line-based TCP robot protocol, the PSD box stream, camera
# sources, the cell file; and network peers that serve any device interface
# over the same protocols (for loopback tests and bridges).
find_package(Protobuf REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)

pointcal_library(drivers DEPS pointcal::kinematics pointcal::vision pointcal::servo pointcal::datasets
                 ${OpenCV_LIBS} Threads::Threads)

# The EGM messages: generated at build time from ABB's published layout. The
# generated header stays private; the public API speaks typed structs.
protobuf_generate_cpp(egm_proto_sources egm_proto_headers ${CMAKE_CURRENT_SOURCE_DIR}/proto/egm.proto)
target_sources(pointcal_drivers PRIVATE ${egm_proto_sources} ${egm_proto_headers})
target_include_directories(pointcal_drivers PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(pointcal_drivers PRIVATE protobuf::libprotobuf)
set_source_files_properties(${egm_proto_sources} PROPERTIES COMPILE_OPTIONS "-w")

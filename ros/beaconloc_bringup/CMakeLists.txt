cmake_minimum_required(VERSION 3.8)
project(beaconloc_bringup NONE)

find_package(ament_cmake REQUIRED)

# A launch-and-parameters package: the node itself is the `beaconloc`
# binary (cargo install --path crates/beaconloc-cli --features ros).
install(DIRECTORY launch config DESTINATION share/${PROJECT_NAME})

ament_package()

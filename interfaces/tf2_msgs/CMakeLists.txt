# tf2_msgs (ROS 2 Jazzy, geometry2 646342c: msg/, srv/, action/ and package.xml unchanged, BSD
# 3-Clause, see LICENSE), built with the rosidl generators from PyPI's ROS 2 wheels instead of
# colcon. scikit-build-core drives this file (pyproject.toml); everything is installed under the
# wheel's data root, which pip lays out under sys.prefix: lib/ (the .so files), lib/pythonX.Y/
# site-packages/tf2_msgs (the Python package), share/tf2_msgs and the ament index entries -- the
# same layout the ROS wheels use, so rclpy, the ament index and msgdefs.py find it.
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(BUILD_TESTING OFF CACHE BOOL "" FORCE)

# The interpreter pip builds for (its prefix holds the ROS wheels' share/ and lib/ trees). In
# pip's isolated build env the build requirements live in an overlay prefix: search both.
if(DEFINED SKBUILD AND DEFINED PYTHON_EXECUTABLE)
  set(Python3_EXECUTABLE "${PYTHON_EXECUTABLE}")
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
    "import sys, os; print(';'.join(dict.fromkeys([os.path.normpath(os.path.join(p, '..', '..', '..')) for p in sys.path if p.endswith('site-packages')] + [sys.prefix])))"
  OUTPUT_VARIABLE _ros_prefixes OUTPUT_STRIP_TRAILING_WHITESPACE)
list(PREPEND CMAKE_PREFIX_PATH ${_ros_prefixes})
string(REPLACE ";" ":" _ros_prefixes_env "${_ros_prefixes}")
set(ENV{AMENT_PREFIX_PATH} "${_ros_prefixes_env}")
# the ROS wheels' cmake modules run python code of theirs (ament_package, rosidl_*): the
# interpreter pip builds for, with the site-packages of every prefix
set(PYTHON_EXECUTABLE "${Python3_EXECUTABLE}")
message(STATUS "tf2_msgs: Python ${Python3_EXECUTABLE}, ROS prefixes ${_ros_prefixes}")

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  "srv/FrameGraph.srv"
  "action/LookupTransform.action"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

# The wheels' exported *__rosidl_generator_py targets name the Python and numpy include
# directories of the machine that built the wheels (/opt/python/cp311-cp311/...), which do not
# exist here (CMake refuses an imported target with a missing include directory): point them at
# this interpreter's. After
# rosidl_generate_interfaces, which finds more of them (service_msgs, action_msgs ...).
set(_py_includes ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _imported)
  if(_target MATCHES "__rosidl_generator_py$")
    set_property(TARGET ${_target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${_py_includes}")
  endif()
endforeach()

ament_package()

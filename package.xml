<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bike_lean_ros</name>
  <version>0.1.0</version>
  <description>Bicycle with a leaning rider: plant simulation, controller and reference nodes.</description>
  <maintainer email="maintainers@bike-lean-ros.invalid">bike_lean_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS 2 packages (imported by bike_lean_ros/ros, bringup/, replay.py, paths.py). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>

  <!-- Python libraries with a rosdep key. -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sympy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- Python libraries without a rosdep key for Jazzy's Ubuntu 24.04: install them with pip
       (requirements.txt holds the tested versions; setup.py's install_requires names them):
       pip package "control" (python-control: LQR design, bike_lean_ros/control),
       pip package "rosbags" (the recorder node, bag reading, replay, plots),
       pip package "numba" (the compiled plant, bike_lean_ros/model/compiled.py; the rosdep
       key python3-numba resolves only on Debian and Ubuntu bionic/focal, not on noble),
       pip packages "dask" and "distributed" (bike-lean sweep runs its points on
       dask.distributed; rosdep has no key for either) and "tqdm" (the sweep's progress bar,
       pinned beside them in requirements.txt). -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

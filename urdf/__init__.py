"""Robot, hand and box models of the project, shipped as package data (the ROS-style package
``compliant_manipulation`` of ``package.xml``). Load them through ``systems.common.models``."""

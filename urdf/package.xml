<?xml version="1.0"?>
<package format="2">
  <name>compliant_manipulation</name>
  <version>0.1.0</version>
  <description>Robot, hand, ball and box models of the compliant-dynamic-manipulation project.
  Every model the project loads lives in this folder and is addressed as
  package://compliant_manipulation/...</description>
  <maintainer email="maintainers@example.org">compliant-dynamic-manipulation authors</maintainer>
  <license>BSD-3-Clause</license>
</package>

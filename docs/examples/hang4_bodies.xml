<?xml version="1.0" encoding="utf-8"?>
<links>
  <link_rigid num="1" name="hang4">
    <joint type="T_XYZ" />
    <physical>
      <mass>0.6</mass>
      <com_location>0 0 0</com_location>
    </physical>
    <parent><num>0</num><location>0 0 0</location></parent>
  </link_rigid>
</links>

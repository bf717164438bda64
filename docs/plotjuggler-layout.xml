<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="propwatch" containers="1">
   <Container>
    <DockSplitter orientation="|" sizes="0.5;0.5" count="2">
     <DockSplitter orientation="-" sizes="0.25;0.25;0.25;0.25" count="4">
      <DockArea name="Accelerometer (m/s²)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <curve name="/imu/linear_acceleration/x" color="#e74c3c"/>
        <curve name="/imu/linear_acceleration/y" color="#2ecc71"/>
        <curve name="/imu/linear_acceleration/z" color="#3498db"/>
       </plot>
      </DockArea>
      <DockArea name="Gyroscope (rad/s)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <curve name="/imu/angular_velocity/x" color="#e74c3c"/>
        <curve name="/imu/angular_velocity/y" color="#2ecc71"/>
        <curve name="/imu/angular_velocity/z" color="#3498db"/>
       </plot>
      </DockArea>
      <DockArea name="Torque commands: roll, pitch, yaw">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <curve name="/torque_setpoint/vector/x" color="#e74c3c"/>
        <curve name="/torque_setpoint/vector/y" color="#2ecc71"/>
        <curve name="/torque_setpoint/vector/z" color="#3498db"/>
       </plot>
      </DockArea>
      <DockArea name="Thrust and motor outputs">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <curve name="/thrust_setpoint/thrust" color="#7f8c8d"/>
        <curve name="/motors/outputs[0]" color="#0072b2"/>
        <curve name="/motors/outputs[1]" color="#e69f00"/>
        <curve name="/motors/outputs[2]" color="#cc79a7"/>
        <curve name="/motors/outputs[3]" color="#56b4e9"/>
       </plot>
      </DockArea>
     </DockSplitter>
     <DockSplitter orientation="-" sizes="0.25;0.25;0.25;0.25" count="4">
      <DockArea name="Damage type probability">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <curve name="/propwatch/estimate/p_none" color="#2ecc71"/>
        <curve name="/propwatch/estimate/p_sym_asym" color="#e74c3c"/>
        <curve name="/propwatch/estimate/p_longitudinal" color="#9b59b6"/>
       </plot>
      </DockArea>
      <DockArea name="P(rotor damaged)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <curve name="/propwatch/estimate/rotor_probs[0]" color="#0072b2"/>
        <curve name="/propwatch/estimate/rotor_probs[1]" color="#e69f00"/>
        <curve name="/propwatch/estimate/rotor_probs[2]" color="#cc79a7"/>
        <curve name="/propwatch/estimate/rotor_probs[3]" color="#56b4e9"/>
       </plot>
      </DockArea>
      <DockArea name="Cut estimates (mm)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <curve name="/propwatch/estimate/cut_sum_mm" color="#e67e22"/>
        <curve name="/propwatch/estimate/cut_diff_mm" color="#3498db"/>
       </plot>
      </DockArea>
      <DockArea name="Declared rotor (0: none or unknown)">
       <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
        <curve name="/propwatch/event/rotor" color="#e74c3c"/>
       </plot>
      </DockArea>
     </DockSplitter>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins/>
 <customMathEquations/>
 <snippets/>
</root>

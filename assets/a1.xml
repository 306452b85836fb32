<mujoco model="a1">
  <compiler angle="radian" inertiafromgeom="false"/>

  <worldbody>
    <body name="trunk">
      <inertial pos="0 0.0041 -0.0005" quat="-0.00182565 0.706381 -0.000642083 0.707829" mass="6" diaginertia="0.0456544 0.0377999 0.0158531"/>
      <joint name="root" type="free"/>
      <geom name="trunk_collision" size="0.1335 0.097 0.057" type="box" conaffinity="0" group="1"/>
      <site name="camera_mount" size="0.01" pos="0.27 0 0.03"/>
      <site name="imu" size="0.01"/>
      <camera name="depth" quat="-0.5 -0.5 0.5 0.5" pos="0.27 0 0.03" fovy="56.5"/>
      <body name="imu_link">
        <inertial pos="0 0 0" mass="0.001" diaginertia="0.0001 0.0001 0.0001"/>
      </body>
      <body name="FR_hip" pos="0.1805 -0.047 0">
        <inertial pos="-0.003311 -0.000635 3.1e-05" quat="0.507528 0.506268 0.491507 0.494499" mass="0.696" diaginertia="0.000807752 0.00055293 0.000468983"/>
        <joint name="FR_hip_joint" range="-0.802851 0.802851" axis="1 0 0" limited="true"/>
        <geom name="FR_hip_collision" size="0.046 0.02" quat="0.707107 0.707107 0 0" type="cylinder" conaffinity="0" group="1"/>
        <body name="FR_thigh_shoulder" pos="0 -0.081 0">
          <geom name="FR_thigh_shoulder_collision" size="0.041 0.016" quat="0.707107 0.707107 0 0" type="cylinder" conaffinity="0" group="1"/>
        </body>
        <body name="FR_thigh" pos="0 -0.0838 0">
          <inertial pos="-0.003237 0.022327 -0.027326" quat="0.999125 -0.00256401 -0.0409531 -0.00806092" mass="1.013" diaginertia="0.00555739 0.00513936 0.00133944"/>
          <joint name="FR_thigh_joint" range="-1.0472 4.18879" axis="0 1 0" limited="true"/>
          <geom name="FR_thigh_collision" size="0.1 0.01225 0.017" pos="0 0 -0.1" quat="0.707107 0 0.707107 0" type="box" conaffinity="0" group="1"/>
          <body name="FR_calf" pos="0 0 -0.2">
            <inertial pos="0.006435 0 -0.107388" quat="0.706908 0.0167774 0.0167774 0.706908" mass="0.166" diaginertia="0.00301402 0.00300468 2.57217e-05"/>
            <joint name="FR_calf_joint" range="-2.69653 -0.916298" axis="0 1 0" limited="true"/>
            <geom name="FR_calf_collision" size="0.1 0.008 0.008" pos="0 0 -0.1" quat="0.707107 0 0.707107 0" type="box" conaffinity="0" group="1"/>
            <body name="FR_foot" pos="0 0 -0.2">
              <inertial pos="0 0 0" mass="0.06" diaginertia="9.6e-06 9.6e-06 9.6e-06"/>
              <geom name="FR_foot_collision" size="0.02" conaffinity="0" group="1" solmix="1000" solref="0.01"/>
              <site name="FR_foot_site"/>
            </body>
          </body>
        </body>
      </body>
      <body name="FL_hip" pos="0.1805 0.047 0">
        <inertial pos="-0.003311 0.000635 3.1e-05" quat="0.494499 0.491507 0.506268 0.507528" mass="0.696" diaginertia="0.000807752 0.00055293 0.000468983"/>
        <joint name="FL_hip_joint" range="-0.802851 0.802851" axis="1 0 0" limited="true"/>
        <geom name="FL_hip_collision" size="0.046 0.02" quat="0.707107 0.707107 0 0" type="cylinder" conaffinity="0" group="1"/>
        <body name="FL_thigh_shoulder" pos="0 0.081 0">
          <geom name="FL_thigh_shoulder_collision" size="0.041 0.016" quat="0.707107 0.707107 0 0" type="cylinder" conaffinity="0" group="1"/>
        </body>
        <body name="FL_thigh" pos="0 0.0838 0">
          <inertial pos="-0.003237 -0.022327 -0.027326" quat="0.999125 0.00256401 -0.0409531 0.00806092" mass="1.013" diaginertia="0.00555739 0.00513936 0.00133944"/>
          <joint name="FL_thigh_joint" range="-1.0472 4.18879" axis="0 1 0" limited="true"/>
          <geom name="FL_thigh_collision" size="0.1 0.01225 0.017" pos="0 0 -0.1" quat="0.707107 0 0.707107 0" type="box" conaffinity="0" group="1"/>
          <body name="FL_calf" pos="0 0 -0.2">
            <inertial pos="0.006435 0 -0.107388" quat="0.706908 0.0167774 0.0167774 0.706908" mass="0.166" diaginertia="0.00301402 0.00300468 2.57217e-05"/>
            <joint name="FL_calf_joint" range="-2.69653 -0.916298" axis="0 1 0" limited="true"/>
            <geom name="FL_calf_collision" size="0.1 0.008 0.008" pos="0 0 -0.1" quat="0.707107 0 0.707107 0" type="box" conaffinity="0" group="1"/>
            <body name="FL_foot" pos="0 0 -0.2">
              <inertial pos="0 0 0" mass="0.06" diaginertia="9.6e-06 9.6e-06 9.6e-06"/>
              <geom name="FL_foot_collision" size="0.02" conaffinity="0" group="1" solmix="1000" solref="0.01"/>
              <site name="FL_foot_site"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.1805 -0.047 0">
        <inertial pos="0.003311 -0.000635 3.1e-05" quat="0.491507 0.494499 0.507528 0.506268" mass="0.696" diaginertia="0.000807752 0.00055293 0.000468983"/>
        <joint name="RR_hip_joint" range="-0.802851 0.802851" axis="1 0 0" limited="true"/>
        <geom name="RR_hip_collision" size="0.046 0.02" quat="0.707107 0.707107 0 0" type="cylinder" conaffinity="0" group="1"/>
        <body name="RR_thigh_shoulder" pos="0 -0.081 0">
          <geom name="RR_thigh_shoulder_collision" size="0.041 0.016" quat="0.707107 0.707107 0 0" type="cylinder" conaffinity="0" group="1"/>
        </body>
        <body name="RR_thigh" pos="0 -0.0838 0">
          <inertial pos="-0.003237 0.022327 -0.027326" quat="0.999125 -0.00256401 -0.0409531 -0.00806092" mass="1.013" diaginertia="0.00555739 0.00513936 0.00133944"/>
          <joint name="RR_thigh_joint" range="-1.0472 4.18879" axis="0 1 0" limited="true"/>
          <geom name="RR_thigh_collision" size="0.1 0.01225 0.017" pos="0 0 -0.1" quat="0.707107 0 0.707107 0" type="box" conaffinity="0" group="1"/>
          <body name="RR_calf" pos="0 0 -0.2">
            <inertial pos="0.006435 0 -0.107388" quat="0.706908 0.0167774 0.0167774 0.706908" mass="0.166" diaginertia="0.00301402 0.00300468 2.57217e-05"/>
            <joint name="RR_calf_joint" range="-2.69653 -0.916298" axis="0 1 0" limited="true"/>
            <geom name="RR_calf_collision" size="0.1 0.008 0.008" pos="0 0 -0.1" quat="0.707107 0 0.707107 0" type="box" conaffinity="0" group="1"/>
            <body name="RR_foot" pos="0 0 -0.2">
              <inertial pos="0 0 0" mass="0.06" diaginertia="9.6e-06 9.6e-06 9.6e-06"/>
              <geom name="RR_foot_collision" size="0.02" conaffinity="0" group="1" solmix="1000" solref="0.01"/>
              <site name="RR_foot_site"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.1805 0.047 0">
        <inertial pos="0.003311 0.000635 3.1e-05" quat="0.506268 0.507528 0.494499 0.491507" mass="0.696" diaginertia="0.000807752 0.00055293 0.000468983"/>
        <joint name="RL_hip_joint" range="-0.802851 0.802851" axis="1 0 0" limited="true"/>
        <geom name="RL_hip_collision" size="0.046 0.02" quat="0.707107 0.707107 0 0" type="cylinder" conaffinity="0" group="1"/>
        <body name="RL_thigh_shoulder" pos="0 0.081 0">
          <geom name="RL_thigh_shoulder_collision" size="0.041 0.016" quat="0.707107 0.707107 0 0" type="cylinder" conaffinity="0" group="1"/>
        </body>
        <body name="RL_thigh" pos="0 0.0838 0">
          <inertial pos="-0.003237 -0.022327 -0.027326" quat="0.999125 0.00256401 -0.0409531 0.00806092" mass="1.013" diaginertia="0.00555739 0.00513936 0.00133944"/>
          <joint name="RL_thigh_joint" range="-1.0472 4.18879" axis="0 1 0" limited="true"/>
          <geom name="RL_thigh_collision" size="0.1 0.01225 0.017" pos="0 0 -0.1" quat="0.707107 0 0.707107 0" type="box" conaffinity="0" group="1"/>
          <body name="RL_calf" pos="0 0 -0.2">
            <inertial pos="0.006435 0 -0.107388" quat="0.706908 0.0167774 0.0167774 0.706908" mass="0.166" diaginertia="0.00301402 0.00300468 2.57217e-05"/>
            <joint name="RL_calf_joint" range="-2.69653 -0.916298" axis="0 1 0" limited="true"/>
            <geom name="RL_calf_collision" size="0.1 0.008 0.008" pos="0 0 -0.1" quat="0.707107 0 0.707107 0" type="box" conaffinity="0" group="1"/>
            <body name="RL_foot" pos="0 0 -0.2">
              <inertial pos="0 0 0" mass="0.06" diaginertia="9.6e-06 9.6e-06 9.6e-06"/>
              <geom name="RL_foot_collision" size="0.02" conaffinity="0" group="1" solmix="1000" solref="0.01"/>
              <site name="RL_foot_site"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="FR_hip" joint="FR_hip_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="FR_thigh" joint="FR_thigh_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="FR_calf" joint="FR_calf_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="FL_hip" joint="FL_hip_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="FL_thigh" joint="FL_thigh_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="FL_calf" joint="FL_calf_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="RR_hip" joint="RR_hip_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="RR_thigh" joint="RR_thigh_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="RR_calf" joint="RR_calf_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="RL_hip" joint="RL_hip_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="RL_thigh" joint="RL_thigh_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
    <general name="RL_calf" joint="RL_calf_joint" ctrlrange="-33.5 33.5" ctrllimited="true" forcelimited="true" forcerange="-33.5 33.5"/>
  </actuator>
</mujoco>

"""Generates hasy_arm_5dof.urdf and its dribbling variant hasy_arm_5dof_dribbling.urdf (run:
python urdf/make_hasy_arm_5dof.py). The numbers and their reasoning are documented in
urdf/README.md; the generated URDFs are committed. The variant differs only in the base height
(0.8 m instead of 1.2 m) and a drawn palm plate on the hand (its mass is part of the hand's)."""

def cyl(m, r, l):  # solid cylinder along its z axis
    return (m*(3*r*r+l*l)/12, m*(3*r*r+l*l)/12, 0.5*m*r*r)

links = [
    # name, mass, com (xyz in link frame), inertia diag, visual length (along -z)
    ("shoulder_yaw", 0.9, (0, 0, -0.04), cyl(0.9, 0.06, 0.08), 0.08),
    ("shoulder_roll", 0.9, (0, 0, -0.05), cyl(0.9, 0.06, 0.10), 0.10),
    ("upper_arm", 2.3, (0, 0, -0.16), cyl(2.3, 0.06, 0.30), 0.32),
    ("forearm", 1.4, (0, 0, -0.13), cyl(1.4, 0.05, 0.26), 0.28),
    ("hand", 0.8, (0, 0, -0.08), cyl(0.8, 0.05, 0.16), 0.16),
]
joints = [
    # name, parent, child, origin xyz in parent, axis
    ("joint1", "base", "shoulder_yaw", (0, 0, 0), (0, 0, 1)),
    ("joint2", "shoulder_yaw", "shoulder_roll", (0, 0, -0.08), (1, 0, 0)),
    ("joint3", "shoulder_roll", "upper_arm", (0, 0, -0.10), (0, 0, 1)),
    ("joint4", "upper_arm", "forearm", (0, 0, -0.32), (0, 1, 0)),
    ("joint5", "forearm", "hand", (0, 0, -0.28), (0, 0, 1)),
]
limits = {"joint1": 65, "joint2": 65, "joint3": 65, "joint4": 65, "joint5": 4}
def write(file_name, robot_name, base_z, plate=False):
    out = ['<?xml version="1.0"?>',
           '<!-- 5-DoF arm resembling the first five joints of the DLR Hand Arm System (Keppler et al.,',
           '     T-RO 2018, Sec. VII): three shoulder joints, elbow, forearm rotation. Generated; the',
           '     mass/inertia choices and their reasoning are in urdf/README.md. Link side only: the',
           '     motors and springs live in systems.elastic.arm.ElasticJointArm. -->',
           f'<robot name="{robot_name}">',
           '  <link name="base">',
           '    <inertial><mass value="5.0"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>',
           '    <visual><origin xyz="0 0 0.05"/><geometry><box size="0.12 0.12 0.1"/></geometry></visual>',
           '  </link>']
    for (name, m, com, I, L) in links:
        out += [f'  <link name="{name}">',
                f'    <inertial><origin xyz="{com[0]} {com[1]} {com[2]}"/><mass value="{m}"/>'
                f'<inertia ixx="{I[0]:.6f}" iyy="{I[1]:.6f}" izz="{I[2]:.6f}" ixy="0" ixz="0" iyz="0"/></inertial>',
                f'    <visual><origin xyz="0 0 {-L/2}"/><geometry><cylinder radius="0.04" length="{L}"/></geometry></visual>']
        if plate and name == "hand":
            # palm plate of systems.dribbling.contact.PlateParams: surface x_H = 0.04 m, radius 0.12 m,
            # centred 0.10 m down the hand (the {EE} frame of diagrams/dribbling/elastic_arm.py)
            out += ['    <visual><origin xyz="0.035 0 -0.10" rpy="0 1.5707963 0"/>'
                    '<geometry><cylinder radius="0.12" length="0.01"/></geometry></visual>']
        out += ['  </link>']
    for (name, p, c, xyz, axis) in joints:
        out += [f'  <joint name="{name}" type="revolute">',
                f'    <parent link="{p}"/><child link="{c}"/>',
                f'    <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/><axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>',
                f'    <limit lower="-3.0" upper="3.0" effort="{limits[name]}" velocity="8.0"/>',
                '  </joint>']
    out += [f'  <joint name="base_weld" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0 0 {base_z}"/></joint>',
            '</robot>']
    open(__import__("pathlib").Path(__file__).with_name(file_name), "w").write("\n".join(out) + "\n")


write("hasy_arm_5dof.urdf", "hasy_arm_5dof", 1.2)
write("hasy_arm_5dof_dribbling.urdf", "hasy_arm_5dof_dribbling", 0.8, plate=True)

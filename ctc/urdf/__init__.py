"""URDF files before and after Pinocchio reads them.

- :mod:`ctc.urdf.validation`: the entry points (:func:`~ctc.urdf.validation.validate_urdf_file`);
- :mod:`ctc.urdf.document`: the XML as Pinocchio's parser reads it (DOCTYPE, encoding, xacro, raw attributes);
- :mod:`ctc.urdf.numbers`: numbers and vectors as urdfdom reads them, rotations;
- :mod:`ctc.urdf.parse`: the items of the document and their checks;
- :mod:`ctc.urdf.inertia`: whether an inertia is a rigid body's, and balancing an almost-valid one;
- :mod:`ctc.urdf.tree`: the kinematic tree (one root, one parent per link, all links reached, depth, mimics);
- :mod:`ctc.urdf.bodies`: links welded into the rigid bodies Pinocchio builds;
- :mod:`ctc.urdf.mass_matrix`: M(q) built from the file, refused when singular;
- :mod:`ctc.urdf.meshes`: where mesh files are searched and found;
- :mod:`ctc.urdf.build`: Pinocchio's model of a checked file, built quietly;
- :mod:`ctc.urdf.agreement`: that model compared with what the check read.
"""

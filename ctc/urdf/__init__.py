"""URDF files before Pinocchio reads them.

- :mod:`ctc.urdf.validation`: the entry points (:func:`~ctc.urdf.validation.validate_urdf_file`);
- :mod:`ctc.urdf.parse`: reading the document with lxml and the checks of each item;
- :mod:`ctc.urdf.tree`: the kinematic tree (one root, one parent per link, all links reached);
- :mod:`ctc.urdf.mass_matrix`: M(q) built from the file, refused when singular;
- :mod:`ctc.urdf.meshes`: where mesh files are searched and found.
"""

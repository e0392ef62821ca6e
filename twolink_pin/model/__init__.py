"""The arm model: :class:`~twolink_pin.model.arm.Arm` on Pinocchio, its URDFs and eq. 3.

- :mod:`~twolink_pin.model.arm`: the :class:`Arm` (dynamics, linearization, state space).
- :mod:`~twolink_pin.model.urdf_check`: every check run on URDF text before Pinocchio's parser.
- :mod:`~twolink_pin.model.urdf_joint_check`: the checks of one ``<joint>``.
- :mod:`~twolink_pin.model.urdf_visual_check`: the checks of visual and collision elements.
- :mod:`~twolink_pin.model.model_bounds`: the documented bounds (joint count, origins, g, ...).
- :mod:`~twolink_pin.model.urdf_source`: a path, XML text or bytes read as text (encodings).
- :mod:`~twolink_pin.model.urdf_prepare`: the checked text rewritten for Pinocchio's parser.
- :mod:`~twolink_pin.model.urdf_load`: reading a URDF source and building the Pinocchio model.
- :mod:`~twolink_pin.model.urdf_template`: the paper's arm as URDF text from its parameters.
- :mod:`~twolink_pin.model.arm_params`: ``Arm.from_params``' parameters checked, as URDF text.
- :mod:`~twolink_pin.model.resources`: where the bundled URDFs are.
- :mod:`~twolink_pin.model.visuals`: the arm's visual model (meshes), loaded on first use.
- :mod:`~twolink_pin.model.example_robots`: arms of example-robot-data by name.
- :mod:`~twolink_pin.model.closed_form`: eq. 3 of the paper in closed form.
- :mod:`~twolink_pin.model.arm_edits`: the arm's parameter edits (``with_payload``, ...).
- :mod:`~twolink_pin.model.urdf_edits`: edits of URDF text (inertials, payload links, damping).
- :mod:`~twolink_pin.model.dynamic_parameters`: the bodies' ``(nv, 10)`` inertial parameters.
- :mod:`~twolink_pin.model.parameter_diff`: the parameters in which two arms differ.
- :mod:`~twolink_pin.model.arm_like`: what rollouts need of an arm (:class:`ArmLike`).
- :mod:`~twolink_pin.model.robots`: naming and loading a robot (paper arm, example-robot-data
  name, URDF path; locked joints) and its default move.
- :mod:`~twolink_pin.model.edits`: parameter edits of an arm as ``{key: number}`` data.
"""

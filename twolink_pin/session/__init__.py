"""Learning from recorded trials, one at a time: the session and the files it reads and writes.

- :mod:`~twolink_pin.session.learning_session`: :class:`~twolink_pin.LearningSession`, the loop
  (next input, record a measured trial, history, rollback) in a crash-safe directory;
- :mod:`~twolink_pin.session.plan`, :mod:`~twolink_pin.session.recorded_plant`,
  :mod:`~twolink_pin.session.history`, :mod:`~twolink_pin.session.setup_config`: what a session
  derives from its configuration, the plant a law learns on between trials, the records;
- :mod:`~twolink_pin.session.stand_in`: a simulated robot that runs the same files;
- :mod:`~twolink_pin.session.report`: status, plot and replay;
- :mod:`~twolink_pin.session.trial_io`: measured trials (:class:`~twolink_pin.session.trial_io.
  MeasuredTrial`) from CSV, ``.npz`` and (with the ``ros`` extra) ROS 2 bags;
- :mod:`~twolink_pin.session.feedforward_io`: the controller's next-trial input file;
- :mod:`~twolink_pin.session.resample`: checking a log and putting it on the ILC grid;
- :mod:`~twolink_pin.session.store`: the crash-safe, locked session directory.

docs/sessions.md describes the formats, the alignment rules and the store's guarantees.
"""

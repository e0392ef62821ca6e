"""Learning from recorded trials, one at a time: the files a session reads and writes.

- :mod:`~twolink_pin.session.trial_io`: measured trials (:class:`~twolink_pin.session.trial_io.
  MeasuredTrial`) from CSV, ``.npz`` and (with the ``ros`` extra) ROS 2 bags;
- :mod:`~twolink_pin.session.feedforward_io`: the controller's next-trial input file;
- :mod:`~twolink_pin.session.resample`: checking a log and putting it on the ILC grid;
- :mod:`~twolink_pin.session.store`: the crash-safe, locked session directory.

docs/sessions.md describes the formats, the alignment rules and the store's guarantees.
"""

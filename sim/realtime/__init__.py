"""A person in the loop: input devices, the stick pilot, real-time pacing and the live Rerun view.

The layer is thin: a device gives a stick value, :class:`sim.realtime.pilot.StickPilot` maps it
(invert, dead zone, gain) to the pilot output, and the ordinary run engine
(:func:`sim.engine.run.run`) flies it, paced by :class:`sim.realtime.pacing.Pacer` and shown
live by :class:`sim.realtime.live.LiveRecorder`.
"""

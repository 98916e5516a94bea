"""mirrorstim protocol: the contract between presenter, authoring and experiment controllers.

Wire messages (`protocol.messages`, `protocol.codec`), the stimulus file format and catalog
(`protocol.stimulus`), and the test-pattern stimulus (`protocol.testpattern`). No GL, no video
decoding: a controller needs only this package and pyzmq.
"""

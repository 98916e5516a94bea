"""mirrorstim protocol: the contract between presenter, authoring and experiment controllers.

Wire messages (`protocol.messages`, `protocol.codec`; reference: `protocol/PROTOCOL.md`), the
controller's client (`protocol.client.PresenterClient`), the stimulus file format and catalog
(`protocol.stimulus`, `protocol.catalog`, `protocol.checksum`), and the test-pattern stimulus
(`protocol.testpattern`). No GL, no video decoding: a controller needs only this package and pyzmq.
"""

"""mirrorstim authoring: the offline toolkit that produces stereo stimuli.

Acquisition, camera calibration, triangulation and feature tracking, the articulated hand and its
inverse kinematics, key-framed animation and editing, stereo rendering and stimulus export.
"""

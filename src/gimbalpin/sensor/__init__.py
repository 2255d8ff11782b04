"""The camera as a sensor: what the rig's camera sees move, and where.

:mod:`.flow` is the image velocity of every pixel of a depth image (the flow field, split into
its rotational and translational parts), :mod:`.ground` the depth image of a ground plane,
:mod:`.blur` the motion blur of an exposure, :mod:`.depth_files` the depth images of depth
cameras (a float ``.npy`` in metres, a 16-bit PNG in millimetres), :mod:`.flow_plot` their
picture. Frames and units: README, "Frames and conventions" and "Image motion over the whole
frame".
"""

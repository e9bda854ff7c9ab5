"""netlfd.vision: the visual, self-supervised coarse stage of coarse-to-fine imitation (Johns 2021).

oHMM-PA (Sec. III-C) brings the arm to the bottleneck pose above the object with a wrist-camera network and
leaves the in-contact part to the key-point HMM. Here:

- :mod:`~.views`: after one demonstration of the bottleneck, the robot takes labelled wrist-camera views at
  random planar offsets around it (no human labels) and keeps them in HDF5 with the camera's intrinsics and
  extrinsics;
- :mod:`~.network`: a small CNN (PyTorch, the optional extra ``pip install -e '.[vision]'``) regresses the
  bottleneck's planar pose in the TCP frame from an image; saved and loaded as a state dict without pickle;
- :mod:`~.coarse`: the coarse controller servoes toward the predicted bottleneck until the prediction
  converges; the fine phase starts where it stopped.

Only :mod:`~.network` needs torch, and only when it is used: without it the rest of netlfd imports and runs,
and the coarse stage raises an ImportError that says how to install it.
"""

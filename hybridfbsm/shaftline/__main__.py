"""``python -m hybridfbsm.shaftline CONFIG [--gap]`` (see :func:`hybridfbsm.shaftline.gap.main`)."""
from .gap import main

raise SystemExit(main())

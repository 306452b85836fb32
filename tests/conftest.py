import os

os.environ.setdefault("WARP_CACHE_PATH", os.path.expanduser("~/.cache/warp"))

import warp as wp  # noqa: E402

wp.config.quiet = True

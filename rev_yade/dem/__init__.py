"""The worker side's YADE code: a REV's scene (`scene.Rev`: `build`, `drive`, `measure`, on `common`),
the packings (`packing`), the contact network (`structure`) and YADE itself (`yadeenv`)."""

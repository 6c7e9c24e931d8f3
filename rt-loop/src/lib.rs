//! rt-loop: the allocation-free 200 Hz controller process. Not yet built: see issue 3.

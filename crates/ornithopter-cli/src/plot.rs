//! Plotting (in progress).

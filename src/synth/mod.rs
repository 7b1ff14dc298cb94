//! Synthetic particle images and exact flows (in progress).

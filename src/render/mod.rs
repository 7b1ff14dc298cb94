//! Figures of displacement fields (TecPIV §3.5): the grey model view with a chosen quantity
//! as semi-transparent colour and the displacement as arrows; profiles along a line; and
//! animations of a series.
//!
//! - [`render`] / [`render_to_png`] draw one field at output size: the image is averaged
//!   down while it is read row by row ([`background`]), so a 50-Mpixel frame never becomes a
//!   full-resolution canvas. [`figure`] documents exactly how each pixel's colour is made.
//! - [`profile()`] samples quantities along a segment with the same bilinear [`Sampler`] as the
//!   colour map, writes them as CSV and plots them, optionally beside an exact synthetic field.
//! - [`animate()`] writes a series of fields as an animated PNG with common colour limits and
//!   arrow scale.
//!
//! Text uses DejaVu Sans, embedded (assets/fonts/, Bitstream Vera licence).

pub mod animate;
pub mod axes;
pub mod background;
pub mod canvas;
pub mod colormap;
pub mod colourbar;
pub mod exact;
pub mod figure;
pub mod lineplot;
pub mod preview;
pub mod profile;
pub mod sample;
pub mod series;
pub mod text;
pub mod title;
pub mod vectors;

pub use animate::{animate, animate_captioned, frame_settings, frame_titles, AnimationSettings};
pub use colormap::{ColourMap, MapKind};
pub use exact::{exact_value, parse_flow};
pub use figure::{
    figure_size, render, render_to_png, scale_from_provenance, title_rows, title_text, vector_plan,
    Figure, RenderSettings,
};
pub use profile::{profile, write_csv, write_profile, Profile, ProfileColumn, ProfileSettings};
pub use sample::{quantity, Quantity, Sampler};
pub use series::{name_pairs, Placement, VectorsOf};
pub use title::Title;

//! Every block's fields, declared once: name, what the value is (kind and
//! dimension), whether the block needs it (and how to write it), the range
//! it must lie in, and what it means.
//!
//! Why a table: the lowering of each block reads its fields through it
//! (`Fields` in `lang::lower`), so the unknown-field diagnostic (with its
//! "did you mean"), the missing-field diagnostic (with its example), the
//! unit and type mismatch (with the field's meaning) and the range error all
//! come from one entry. A new field is an entry here plus the line that uses
//! its value; the docs test (`tests/block_schemas.rs`) checks that
//! docs/language.md names every field, and editors can list them.

use crate::lang::units::Dim;

/// What a field holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A constant quantity of this dimension.
    Quantity(Dim),
    /// A value per band: a constant, a formula of λ or a table column.
    Spectrum(Dim),
    /// A whole number.
    Count,
    /// Two whole numbers, `a x b`.
    Counts,
    /// Two lengths, `a m x b m`.
    Lengths,
    /// A tuple of this many quantities of this dimension.
    Vector(usize, Dim),
    /// One keyword of this group (see `lang::builtins::KEYWORDS`).
    Keyword(&'static str),
    /// Text in quotes.
    Text,
    /// A structured value (a record, a list, a constructor's result),
    /// checked by the block's own code.
    Value,
}

/// How a range's bounds are printed, and the factor from canonical SI to it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shown {
    /// Degrees (canonical radians), printed `30°`.
    Deg,
    /// Metres, printed `(0, 10] m`.
    Metre,
    /// Nanometres (canonical metres).
    Nm,
    /// Metres per second.
    MetrePerSecond,
    /// A plain number.
    Plain,
}

impl Shown {
    /// Canonical SI units per shown unit.
    pub fn per_unit(self) -> f64 {
        match self {
            Shown::Deg => std::f64::consts::PI / 180.0,
            Shown::Nm => 1e-9,
            Shown::Metre | Shown::MetrePerSecond | Shown::Plain => 1.0,
        }
    }

    fn suffix(self) -> &'static str {
        match self {
            Shown::Deg => "°",
            Shown::Metre => " m",
            Shown::Nm => " nm",
            Shown::MetrePerSecond => " m/s",
            Shown::Plain => "",
        }
    }

    /// `x` (canonical) in this unit, with the unit.
    pub fn show(self, x: f64) -> String {
        format!(
            "{}{}",
            super::significant(x / self.per_unit()),
            self.suffix()
        )
    }
}

/// The values a field may take, in [`Shown`] units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
    /// Whether `lo` itself is excluded.
    pub lo_open: bool,
    /// Whether `hi` itself is excluded.
    pub hi_open: bool,
    pub shown: Shown,
}

impl Range {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64, shown: Shown) -> Range {
        Range {
            lo,
            hi,
            lo_open: false,
            hi_open: false,
            shown,
        }
    }

    /// `(lo, hi]`.
    pub const fn above(lo: f64, hi: f64, shown: Shown) -> Range {
        Range {
            lo,
            hi,
            lo_open: true,
            hi_open: false,
            shown,
        }
    }

    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64, shown: Shown) -> Range {
        Range {
            lo,
            hi,
            lo_open: true,
            hi_open: true,
            shown,
        }
    }

    /// Whether the canonical value `x` lies inside (NaN never does).
    pub fn contains(&self, x: f64) -> bool {
        let v = x / self.shown.per_unit();
        let lo_ok = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let hi_ok = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        lo_ok && hi_ok
    }

    /// The interval as written in messages: `[0°, 180°]`, `(0, 10] m`.
    pub fn text(&self) -> String {
        let (l, r) = (
            if self.lo_open { "(" } else { "[" },
            if self.hi_open { ")" } else { "]" },
        );
        let n = |x: f64| {
            if x.is_infinite() {
                "∞".to_string()
            } else {
                super::significant(x)
            }
        };
        match self.shown {
            Shown::Deg => format!("{l}{}°, {}°{r}", n(self.lo), n(self.hi)),
            s => format!("{l}{}, {}{r}{}", n(self.lo), n(self.hi), s.suffix()),
        }
    }
}

/// One field of a block.
#[derive(Clone, Copy, Debug)]
pub struct FieldSpec {
    pub name: &'static str,
    pub kind: Kind,
    /// How to write the field when the block needs it and it is missing
    /// (None: optional, or needed only with other fields, which the block's
    /// code checks).
    pub required: Option<&'static str>,
    pub range: Option<Range>,
    /// What the value means (in unit errors, hover and the docs' tables).
    pub doc: &'static str,
    /// Help for a value out of range.
    pub hint: &'static str,
}

impl FieldSpec {
    /// An optional field.
    pub const fn new(name: &'static str, kind: Kind, doc: &'static str) -> FieldSpec {
        FieldSpec {
            name,
            kind,
            required: None,
            range: None,
            doc,
            hint: "",
        }
    }

    /// The field is needed; `example` shows how to write it.
    pub const fn required(mut self, example: &'static str) -> FieldSpec {
        self.required = Some(example);
        self
    }

    /// The value must lie in `range`; `hint` helps the user who misses it.
    pub const fn range(mut self, range: Range, hint: &'static str) -> FieldSpec {
        self.range = Some(range);
        self.hint = hint;
        self
    }
}

/// A block's (or a record's) fields.
#[derive(Debug)]
pub struct BlockSchema {
    /// The block's keyword or the record's constructor (`sun`, `camera`, `mesh`).
    pub name: &'static str,
    pub fields: &'static [FieldSpec],
}

impl BlockSchema {
    /// The entry for `name` (None: not a field of this block).
    pub fn field(&self, name: &str) -> Option<&'static FieldSpec> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// The field names, in the order declared.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.fields.iter().map(|f| f.name)
    }
}

use Kind::*;

const fn q(name: &'static str, dim: Dim, doc: &'static str) -> FieldSpec {
    FieldSpec::new(name, Quantity(dim), doc)
}

/// `bands .. { width = .., sampling = .. }`.
pub static BANDS: BlockSchema = BlockSchema {
    name: "bands",
    fields: &[
        q("width", Dim::LENGTH, "every band's width")
            .range(Range::above(0.0, 1000.0, Shown::Nm), "e.g. `width = 10 nm`"),
        FieldSpec::new(
            "sampling",
            Keyword("sampling"),
            "how a band's value is taken: `mean` over the band or at its `centre`",
        ),
    ],
};

/// `sun { .. }`.
pub static SUN: BlockSchema = BlockSchema {
    name: "sun",
    fields: &[
        FieldSpec::new(
            "position",
            Value,
            "the sun's place by `ephemeris(time, lat, lon)` (instead of zenith and azimuth)",
        ),
        q("zenith", Dim::ANGLE, "the sun's zenith angle").range(
            Range::closed(0.0, 180.0, Shown::Deg),
            "0° is overhead, 90° on the horizon",
        ),
        q("azimuth", Dim::ANGLE, "the sun's azimuth"),
        FieldSpec::new(
            "irradiance",
            Spectrum(Dim::SPECTRAL_IRRADIANCE),
            "the solar spectral irradiance on a surface facing the sun",
        )
        .required("e.g. `irradiance = std.solar.extraterrestrial`"),
        q("half_angle", Dim::ANGLE, "the disk's angular radius").range(
            Range::closed(0.0, 10.0, Shown::Deg),
            "the solar disk's angular radius is about 0.27°",
        ),
    ],
};

/// `moon { .. }`.
pub static MOON: BlockSchema = BlockSchema {
    name: "moon",
    fields: &[
        FieldSpec::new(
            "position",
            Value,
            "the moon's place and phase by `ephemeris(time, lat, lon)` (instead of zenith, azimuth and phase)",
        ),
        q("zenith", Dim::ANGLE, "the moon's zenith angle").range(
            Range::closed(0.0, 180.0, Shown::Deg),
            "0° is overhead, 90° on the horizon",
        ),
        q("azimuth", Dim::ANGLE, "the moon's azimuth"),
        q(
            "phase",
            Dim::ANGLE,
            "the phase angle Sun–Moon–Earth (0° full moon, 90° a quarter, 180° new)",
        )
        .range(
            Range::closed(0.0, 180.0, Shown::Deg),
            "0° is a full moon, 180° a new one",
        ),
        FieldSpec::new(
            "sunlight",
            Spectrum(Dim::SPECTRAL_IRRADIANCE),
            "the solar irradiance at 1 au that lights the moon (its reflection is a placeholder: a Lambert sphere of albedo 0.12)",
        ),
        FieldSpec::new(
            "irradiance",
            Spectrum(Dim::SPECTRAL_IRRADIANCE),
            "a measured lunar spectral irradiance on a surface facing the moon (instead of `sunlight`)",
        ),
        q("half_angle", Dim::ANGLE, "the disk's angular radius").range(
            Range::closed(0.0, 10.0, Shown::Deg),
            "the lunar disk's angular radius is about 0.26°",
        ),
    ],
};

/// `sky { .. }`.
pub static SKY: BlockSchema = BlockSchema {
    name: "sky",
    fields: &[
        FieldSpec::new(
            "radiance",
            Value,
            "the sky's radiance model (`std.sky.uniform`, `cardioidal`, `cie_clear`, `tabulated`)",
        )
        .required("e.g. `radiance = std.sky.cardioidal(0.05 W/m^2/sr/nm)`"),
        FieldSpec::new(
            "quads",
            Counts,
            "the dome's zenith × azimuth quads that photons leave from",
        ),
    ],
};

/// `surface { .. }`.
pub static SURFACE: BlockSchema = BlockSchema {
    name: "surface",
    fields: &[
        FieldSpec::new(
            "waves",
            Value,
            "a wave spectrum (`jonswap(..)`, `pierson_moskowitz(..)`) or `flat`",
        ),
        FieldSpec::new(
            "extent",
            Lengths,
            "the side of the wave field's periodic tile",
        ),
        FieldSpec::new("grid", Counts, "the wave field's grid points"),
        FieldSpec::new("seed", Count, "the wave field's random phases"),
        q(
            "wind",
            Dim::SPEED,
            "wind speed for the Cox–Munk sub-grid slopes",
        )
        .range(
            Range::closed(0.0, 60.0, Shown::MetrePerSecond),
            "Cox and Munk measured slopes up to about 14 m/s",
        ),
    ],
};

/// `bottom { .. }`.
pub static BOTTOM: BlockSchema = BlockSchema {
    name: "bottom",
    fields: &[
        FieldSpec::new(
            "depth",
            Quantity(Dim::LENGTH),
            "depth of the sea floor, or a `bathymetry(\"grid.asc\")`",
        )
        .required("e.g. `depth = 10 m` or `depth = bathymetry(\"floor.asc\")`"),
        FieldSpec::new(
            "reflectance",
            Spectrum(Dim::NONE),
            "the floor's Lambertian reflectance",
        )
        .required("e.g. `reflectance = 0.2` or `std.bottoms.sand`"),
    ],
};

/// `mesh("file.glb", ..)` of an `object`.
pub static MESH: BlockSchema = BlockSchema {
    name: "mesh",
    fields: &[
        FieldSpec::new("path", Text, "the glTF file"),
        FieldSpec::new("material", Value, "`lambertian(ρ)`"),
        FieldSpec::new(
            "position",
            Vector(3, Dim::LENGTH),
            "where the mesh's origin goes",
        ),
        q("scale", Dim::NONE, "a scale factor"),
        q("rotate", Dim::ANGLE, "a turn about the vertical"),
    ],
};

/// `camera { .. }`.
pub static CAMERA: BlockSchema = BlockSchema {
    name: "camera",
    fields: &[
        FieldSpec::new("position", Vector(3, Dim::LENGTH), "where the camera is")
            .required("e.g. `position = (0 m, 0 m, 1500 m)`"),
        FieldSpec::new("look_at", Vector(3, Dim::LENGTH), "the point it looks at")
            .required("e.g. `look_at = (0 m, 0 m, 0 m)`"),
        FieldSpec::new(
            "up",
            Vector(3, Dim::NONE),
            "the direction that is up in the image",
        ),
        q("fov", Dim::ANGLE, "horizontal field of view")
            .required("e.g. `fov = 30 deg`")
            .range(Range::open(0.0, 179.0, Shown::Deg), "e.g. `fov = 30 deg`"),
        FieldSpec::new("resolution", Counts, "pixels across × down")
            .required("e.g. `resolution = 256 x 256`"),
        FieldSpec::new(
            "response",
            Value,
            "the sensor's bands: `gaussian { .. }` or a list of curves",
        ),
        FieldSpec::new(
            "detector",
            Value,
            "photon counts and SNR: `detector { aperture, exposure, qe, read_noise }`",
        ),
    ],
};

/// `radiometer { .. }`.
pub static RADIOMETER: BlockSchema = BlockSchema {
    name: "radiometer",
    fields: &[
        FieldSpec::new(
            "at",
            Vector(2, Dim::LENGTH),
            "where the profile is, (east, north)",
        ),
        FieldSpec::new("depths", Value, "the depths, a range or a list")
            .required("e.g. `depths = 0 m .. 10 m step 1 m`"),
        FieldSpec::new("measure", Value, "the quantities written (all when absent)"),
        q(
            "footprint",
            Dim::LENGTH,
            "side of the square the radiometer averages over",
        )
        .range(
            Range::open(0.0, f64::INFINITY, Shown::Metre),
            "e.g. `footprint = 10 m`",
        ),
        FieldSpec::new(
            "view",
            Vector(2, Dim::ANGLE),
            "(zenith, azimuth) of an above-surface radiance view",
        ),
        FieldSpec::new(
            "response",
            Value,
            "the sensor's bands: `gaussian { .. }` or a list of curves",
        ),
    ],
};

/// `detector { .. }` of a camera.
pub static DETECTOR: BlockSchema = BlockSchema {
    name: "detector",
    fields: &[
        q("aperture", Dim::LENGTH, "the entrance pupil's diameter")
            .required("the entrance pupil's diameter, e.g. `aperture = 5 cm`"),
        q("exposure", Dim::TIME, "the integration time")
            .required("the integration time, e.g. `exposure = 10 ms`"),
        FieldSpec::new("qe", Spectrum(Dim::NONE), "the quantum efficiency")
            .required("the quantum efficiency, e.g. `qe = 0.6`"),
        q("read_noise", Dim::NONE, "electrons rms")
            .required("electrons rms, e.g. `read_noise = 10`"),
    ],
};

/// `gaussian { .. }` response of a sensor.
pub static GAUSSIAN: BlockSchema = BlockSchema {
    name: "gaussian",
    fields: &[
        FieldSpec::new("centres", Value, "each band's centre wavelength"),
        FieldSpec::new("fwhm", Value, "each band's full width at half maximum"),
        FieldSpec::new("names", Value, "each band's name"),
        FieldSpec::new("approximates", Text, "the instrument the bands stand for"),
    ],
};

/// `render { .. }`.
pub static RENDER: BlockSchema = BlockSchema {
    name: "render",
    fields: &[
        FieldSpec::new(
            "photons",
            Count,
            "pass-1 photons (0 or absent: the quality preset's target error picks them)",
        ),
        FieldSpec::new(
            "quality",
            Keyword("quality"),
            "`draft`, `standard` or `final`",
        ),
        FieldSpec::new("seed", Count, "the random seed"),
        FieldSpec::new(
            "integrator",
            Keyword("integrator"),
            "`photon_map` or the reference `path` tracer",
        ),
        FieldSpec::new(
            "area",
            Keyword("area"),
            "what the propagation area covers: `scene_extent` or `camera_views`",
        ),
        q("camera_truncation", Dim::ANGLE, "the cameras' forward-peak cone").range(
            Range::closed(0.0, 90.0, Shown::Deg),
            "60 deg is the default; 20 deg keeps rays near their pixel's direction (fewer bright specks, more grain)",
        ),
    ],
};

/// `lamp NAME { .. }`.
pub static LAMP: BlockSchema = BlockSchema {
    name: "lamp",
    fields: &[
        FieldSpec::new(
            "position",
            Vector(3, Dim::LENGTH),
            "where the lamp is (or `on` a camera)",
        ),
        FieldSpec::new("on", Text, "the camera the lamp rides on"),
        FieldSpec::new(
            "offset",
            Vector(3, Dim::LENGTH),
            "(right, up, forward) from the camera it rides on",
        ),
        FieldSpec::new("aim", Vector(3, Dim::NONE), "the beam's axis"),
        FieldSpec::new(
            "aim_at",
            Vector(3, Dim::LENGTH),
            "a point on the beam's axis",
        ),
        FieldSpec::new(
            "beam",
            Value,
            "the beam pattern: `lamps.spot(..)`, `lamps.tabulated(..)`, `lamps.isotropic`",
        ),
        FieldSpec::new(
            "intensity",
            Spectrum(Dim::SPECTRAL_INTENSITY),
            "spectral intensity on the beam's axis",
        ),
        FieldSpec::new(
            "power",
            Spectrum(Dim::SPECTRAL_POWER),
            "spectral power over all directions",
        ),
        q("radius", Dim::LENGTH, "the lamp's radius").range(
            Range::above(0.0, 10.0, Shown::Metre),
            "the radius of the glowing head, e.g. `radius = 5 cm`",
        ),
    ],
};

/// Every schema, for editors and the docs test.
pub static ALL: [&BlockSchema; 15] = [
    &BANDS,
    &SUN,
    &MOON,
    &SKY,
    &SURFACE,
    &BOTTOM,
    &MESH,
    &CAMERA,
    &RADIOMETER,
    &DETECTOR,
    &GAUSSIAN,
    &RENDER,
    &LAMP,
    &MEDIUM,
    &CONSTITUENT,
];

/// The fields of a `medium` block itself (its `constituent` and `layer`
/// items are lowered by its own code).
pub static MEDIUM: BlockSchema = BlockSchema {
    name: "medium",
    fields: &[
        FieldSpec::new("base", Value, "the water itself, e.g. `water.sea`")
            .required("e.g. `base = water.sea` after `import std.water`"),
        FieldSpec::new(
            "n",
            Spectrum(Dim::NONE),
            "the water's index of refraction (from the base water when absent)",
        ),
    ],
};

/// The fields of a `constituent` (and of the base water's record).
pub static CONSTITUENT: BlockSchema = BlockSchema {
    name: "constituent",
    fields: &[
        FieldSpec::new("a", Spectrum(Dim::PER_LENGTH), "absorption coefficient"),
        FieldSpec::new("b", Spectrum(Dim::PER_LENGTH), "scattering coefficient"),
        FieldSpec::new("phase", Value, "the phase function, e.g. `hg(0.9)`"),
    ],
};

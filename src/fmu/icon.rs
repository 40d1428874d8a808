//! `model.png`, the icon FMI 2.0 lets an FMU carry (section 2.2.1 of the standard: tools
//! such as Dymola, OpenModelica and SimulationX show it on the block). Drawn here, at
//! build time, so that it is reproducible and needs no asset: the arm itself, from its
//! forward kinematics (eq. 3.1) at a fixed pose, as a white stick figure on a background
//! whose colour says the role (plant blue, trajectory green, controller orange), with a
//! mark for the role in the lower right corner.

use nalgebra::Vector3;

use super::catalogue::{FmuKind, Robot};
use crate::dynamics::{Arm, JointVector, Workspace};

/// Side of the square icon in pixels.
pub const ICON_SIZE: u32 = 128;

type Rgb = [u8; 3];

/// The PNG bytes of the icon of `kind`.
pub fn model_png(kind: FmuKind) -> Vec<u8> {
    let (robot, background) = match kind {
        FmuKind::Plant(robot) => (robot, [0x3b, 0x5f, 0x8f]),
        FmuKind::Trajectory(robot) => (robot, [0x2e, 0x7d, 0x4f]),
        FmuKind::Controller(robot, _) => (robot, [0xc8, 0x6a, 0x1c]),
    };
    let mut canvas = Canvas::new(ICON_SIZE as usize, background);
    let joints = joint_positions(robot);
    let (ground, figure) = fit_to_icon(&joints, ICON_SIZE as f64);
    canvas.segment(
        [ground[0] - 22.0, ground[1]],
        [ground[0] + 22.0, ground[1]],
        4.0,
        [0xdd, 0xdd, 0xdd],
    );
    for pair in figure.windows(2) {
        canvas.segment(pair[0], pair[1], 5.5, [0xff, 0xff, 0xff]);
    }
    for &joint in &figure[..figure.len() - 1] {
        canvas.disc(joint, 6.0, [0x20, 0x20, 0x20]);
        canvas.disc(joint, 3.5, [0xff, 0xff, 0xff]);
    }
    let size = ICON_SIZE as f64;
    let corner = [size - 18.0, size - 18.0];
    match kind {
        // A plant: a filled square (the physical system).
        FmuKind::Plant(_) => canvas.square(corner, 9.0, [0xff, 0xff, 0xff]),
        // A trajectory: a ring (the reference it draws).
        FmuKind::Trajectory(_) => {
            canvas.disc(corner, 10.0, [0xff, 0xff, 0xff]);
            canvas.disc(corner, 6.0, background);
        }
        // A controller: a filled disc (the feedback law's summing point).
        FmuKind::Controller(..) => canvas.disc(corner, 10.0, [0xff, 0xff, 0xff]),
    }
    canvas.encode()
}

/// The frame origins o(0) … o(N) of the arm at a pose that shows its links apart.
fn joint_positions(robot: Robot) -> Vec<Vector3<f64>> {
    fn origins<const N: usize>(arm: Arm<N>, pose: [f64; N]) -> Vec<Vector3<f64>> {
        let mut workspace = Workspace::<N>::new();
        arm.forward_kinematics(&JointVector::from(pose), &mut workspace);
        (0..=N).map(|i| workspace.frame_origin(i)).collect()
    }
    // The registry's pose for a built-in arm, else the middle of the arm's reference.
    let pose: Vec<f64> = match robot {
        Robot::Builtin(arm) => arm.icon_pose.map(<[f64]>::to_vec),
        Robot::Loaded(_) => None,
    }
    .unwrap_or_else(|| robot.reference().iter().map(|joint| joint.offset).collect());
    crate::with_joint_count!(robot.dof(), N => match robot.arm::<N>() {
        Ok(arm) => origins(arm, std::array::from_fn(|i| pose[i])),
        Err(_) => vec![Vector3::zeros(), Vector3::z()],
    }, else vec![Vector3::zeros(), Vector3::z()])
}

/// Project onto the drawing plane (RR: its own x–y plane, gravity −y; the others a
/// three-quarter view with z up) and scale into the icon with a margin; pixel y grows
/// downwards. Returns the base's ground point and the projected joints.
fn fit_to_icon(joints: &[Vector3<f64>], size: f64) -> ([f64; 2], Vec<[f64; 2]>) {
    let planar = joints.iter().all(|p| p.z.abs() < 1e-12);
    let project = |p: &Vector3<f64>| {
        if planar {
            [p.x, p.y]
        } else {
            [p.x - 0.45 * p.y, p.z + 0.25 * p.y]
        }
    };
    let mut points: Vec<[f64; 2]> = joints.iter().map(project).collect();
    // For the spatial arms the figure stands on the ground plane z = 0 below o(0).
    if !planar {
        points.insert(0, [points[0][0], 0.0]);
    }
    let (min_x, max_x, min_y, max_y) = points.iter().fold(
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
        |(a, b, c, d), p| (a.min(p[0]), b.max(p[0]), c.min(p[1]), d.max(p[1])),
    );
    let margin = 22.0;
    let scale = (size - 2.0 * margin) / (max_x - min_x).max(max_y - min_y).max(1e-9);
    let offset_x = (size - (max_x - min_x) * scale) / 2.0;
    let offset_y = (size - (max_y - min_y) * scale) / 2.0;
    let to_pixel = |p: &[f64; 2]| {
        [
            offset_x + (p[0] - min_x) * scale,
            size - offset_y - (p[1] - min_y) * scale,
        ]
    };
    let figure: Vec<[f64; 2]> = points.iter().map(to_pixel).collect();
    (figure[0], figure)
}

/// An RGB raster with antialiased-enough shapes (coverage sampled 4 × 4 per pixel).
struct Canvas {
    size: usize,
    pixels: Vec<Rgb>,
}

impl Canvas {
    fn new(size: usize, background: Rgb) -> Self {
        let mut canvas = Self {
            size,
            pixels: vec![background; size * size],
        };
        // Rounded corners: fade to transparent-looking white is not possible in RGB, so
        // the corners take the background of most tool palettes, a light grey.
        let radius = size as f64 / 8.0;
        let corner = [0xf0, 0xf0, 0xf0];
        canvas.paint(corner, |x, y| {
            let cx = x.clamp(radius, size as f64 - radius);
            let cy = y.clamp(radius, size as f64 - radius);
            (x - cx).hypot(y - cy) > radius
        });
        canvas
    }

    fn segment(&mut self, a: [f64; 2], b: [f64; 2], width: f64, colour: Rgb) {
        self.paint(colour, |x, y| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let length2 = dx * dx + dy * dy;
            let t = if length2 > 0.0 {
                (((x - a[0]) * dx + (y - a[1]) * dy) / length2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (x - a[0] - t * dx).hypot(y - a[1] - t * dy) <= width / 2.0
        });
    }

    fn disc(&mut self, centre: [f64; 2], radius: f64, colour: Rgb) {
        self.paint(colour, |x, y| (x - centre[0]).hypot(y - centre[1]) <= radius);
    }

    fn square(&mut self, centre: [f64; 2], half_side: f64, colour: Rgb) {
        self.paint(colour, |x, y| {
            (x - centre[0]).abs() <= half_side && (y - centre[1]).abs() <= half_side
        });
    }

    /// Blend `colour` into every pixel by the share of its 16 sample points inside.
    fn paint(&mut self, colour: Rgb, inside: impl Fn(f64, f64) -> bool) {
        const SAMPLES: usize = 4;
        for row in 0..self.size {
            for column in 0..self.size {
                let mut covered = 0;
                for sy in 0..SAMPLES {
                    for sx in 0..SAMPLES {
                        let x = column as f64 + (sx as f64 + 0.5) / SAMPLES as f64;
                        let y = row as f64 + (sy as f64 + 0.5) / SAMPLES as f64;
                        covered += usize::from(inside(x, y));
                    }
                }
                if covered > 0 {
                    let share = covered as f64 / (SAMPLES * SAMPLES) as f64;
                    let pixel = &mut self.pixels[row * self.size + column];
                    for (channel, target) in pixel.iter_mut().zip(colour) {
                        *channel = (f64::from(*channel) * (1.0 - share) + f64::from(target) * share).round() as u8;
                    }
                }
            }
        }
    }

    fn encode(&self) -> Vec<u8> {
        let mut bytes = Vec::new();
        let side = self.size as u32;
        let mut encoder = png::Encoder::new(&mut bytes, side, side);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().expect("writing a PNG header into memory");
        let data: Vec<u8> = self.pixels.iter().flatten().copied().collect();
        writer.write_image_data(&data).expect("writing PNG data into memory");
        writer.finish().expect("finishing a PNG in memory");
        bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_icon_is_a_png_of_the_declared_size_and_they_differ_by_role() {
        let decode = |bytes: Vec<u8>| {
            let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
            let mut reader = decoder.read_info().unwrap();
            let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
            let info = reader.next_frame(&mut pixels).unwrap();
            assert_eq!((info.width, info.height), (ICON_SIZE, ICON_SIZE));
            pixels
        };
        let ur10 = Robot::builtin("ur10").unwrap();
        let plant = decode(model_png(FmuKind::Plant(ur10)));
        let controller = decode(model_png(FmuKind::Controller(ur10, crate::control::Law::Asmc)));
        let rr = decode(model_png(FmuKind::Plant(Robot::builtin("rr").unwrap())));
        assert_ne!(plant, controller);
        assert_ne!(plant, rr);
        // The stick figure is there: a good share of the pixels are white.
        let white = plant.chunks(3).filter(|p| p == &[0xff, 0xff, 0xff]).count();
        assert!(white > 300, "{white} white pixels");
    }
}

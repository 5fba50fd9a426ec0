//! The pinhole camera of an IAI, read from its `camera` metadata, for the directions of background pixels.

use glam::DVec3;
use iai_io::Metadata;

use super::RenderError;

/// The fixed pinhole camera a scene was captured with: where each pixel looks.
///
/// Read from the metadata key `camera` that capture writes and `.lmap` files copy from their `.iai`:
/// `{"model":"pinhole","eye":[x,y,z],"target":[x,y,z],"up":[x,y,z],"vfov_deg":f}` (world frame, z up).
/// Pixel (x, y) of a W × H image (row 0 at the top) looks through the point
/// `((2(x + ½)/W − 1) · tan(vfov/2) · W/H, (1 − 2(y + ½)/H) · tan(vfov/2))` of the image plane at unit distance
/// in front of the eye, in the (right, up) frame of the camera.
///
/// # Examples
/// ```
/// use relight::Camera;
/// let camera = Camera::from_json(r#"{"model":"pinhole","eye":[0,-5,0],"target":[0,0,0],"up":[0,0,1],"vfov_deg":40}"#)?;
/// let d = camera.ray_direction(50, 50, 101, 101); // the centre pixel looks at the target
/// assert!((d.y - 1.0).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The centre of projection.
    pub eye: DVec3,
    /// Unit viewing direction.
    pub forward: DVec3,
    /// Unit vector towards the right of the image.
    pub right: DVec3,
    /// Unit vector towards the top of the image.
    pub up: DVec3,
    /// Vertical field of view in radians, in (0, π).
    pub vertical_fov: f64,
}

impl Camera {
    /// The metadata key that holds the camera.
    pub const METADATA_KEY: &'static str = "camera";

    /// A camera at `eye` looking at `target`, with `up` pointing towards the top of the image.
    ///
    /// # Errors
    /// [`RenderError::Camera`] if the points coincide, `up` is parallel to the viewing direction, a value is not
    /// finite, or the field of view is outside (0°, 180°).
    pub fn look_at(
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        vertical_fov: f64,
    ) -> Result<Camera, RenderError> {
        let bad = |detail: &str| Err(RenderError::Camera { detail: detail.to_owned() });
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return bad("a coordinate is not finite");
        }
        if !(vertical_fov > 0.0 && vertical_fov < std::f64::consts::PI) {
            return bad("the vertical field of view is not in (0°, 180°)");
        }
        let Some(forward) = (target - eye).try_normalize() else {
            return bad("eye and target coincide");
        };
        let Some(right) = forward.cross(up).try_normalize() else {
            return bad("up is parallel to the viewing direction");
        };
        let up = right.cross(forward);
        Ok(Camera { eye, forward, right, up, vertical_fov })
    }

    /// Parses the JSON form (see the type's docs).
    ///
    /// # Errors
    /// [`RenderError::Camera`] naming what is wrong: not JSON, a model other than `pinhole`, a missing or
    /// malformed field, or a degenerate camera (see [`look_at`](Camera::look_at)).
    pub fn from_json(json: &str) -> Result<Camera, RenderError> {
        let bad = |detail: String| RenderError::Camera { detail };
        let v: serde_json::Value =
            serde_json::from_str(json).map_err(|e| bad(format!("not JSON: {e}")))?;
        let model = v.get("model").and_then(|m| m.as_str()).unwrap_or("pinhole");
        if model != "pinhole" {
            return Err(bad(format!("unsupported camera model {model:?} (expected \"pinhole\")")));
        }
        let vec3 = |key: &str| -> Result<DVec3, RenderError> {
            let a = v
                .get(key)
                .and_then(|a| a.as_array())
                .filter(|a| a.len() == 3)
                .ok_or_else(|| bad(format!("field {key:?} is not an array of 3 numbers")))?;
            let mut out = [0.0; 3];
            for (o, x) in out.iter_mut().zip(a) {
                *o = x
                    .as_f64()
                    .ok_or_else(|| bad(format!("field {key:?} is not an array of 3 numbers")))?;
            }
            Ok(DVec3::from_array(out))
        };
        let vfov = v
            .get("vfov_deg")
            .and_then(|f| f.as_f64())
            .ok_or_else(|| bad("field \"vfov_deg\" is not a number".to_owned()))?;
        Camera::look_at(vec3("eye")?, vec3("target")?, vec3("up")?, vfov.to_radians())
    }

    /// The camera of a file's metadata; `None` if it has no `camera` key.
    ///
    /// # Errors
    /// As [`from_json`](Camera::from_json) if the key is there but malformed.
    pub fn from_metadata(metadata: &Metadata) -> Result<Option<Camera>, RenderError> {
        metadata.get(Camera::METADATA_KEY).map(|json| Camera::from_json(json)).transpose()
    }

    /// The JSON form, as capture writes it (`eye`, `target` = eye + forward, `up`, `vfov_deg`).
    pub fn to_json(&self) -> String {
        let t = self.eye + self.forward;
        format!(
            r#"{{"model":"pinhole","eye":[{},{},{}],"target":[{},{},{}],"up":[{},{},{}],"vfov_deg":{}}}"#,
            self.eye.x,
            self.eye.y,
            self.eye.z,
            t.x,
            t.y,
            t.z,
            self.up.x,
            self.up.y,
            self.up.z,
            self.vertical_fov.to_degrees()
        )
    }

    /// The unit direction of the ray through the centre of pixel `(x, y)` of a `width × height` image.
    pub fn ray_direction(&self, x: u32, y: u32, width: u32, height: u32) -> DVec3 {
        let tan = (self.vertical_fov / 2.0).tan();
        let aspect = width as f64 / height as f64;
        let sx = (2.0 * (x as f64 + 0.5) / width as f64 - 1.0) * tan * aspect;
        let sy = (1.0 - 2.0 * (y as f64 + 0.5) / height as f64) * tan;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }
}

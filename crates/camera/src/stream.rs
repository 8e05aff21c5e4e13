//! V4L2 memory-mapped streaming with the buffer's timestamp and sequence
//! number.
//!
//! `linuxvideo` (0.3.5) opens the device, negotiates the format and sets
//! controls, but its `ReadStream` hands out only a buffer's bytes and
//! flags: the capture timestamp and the driver's sequence number, which the
//! instrument needs (frame timing for odometry, gaps for dropped frames),
//! are dropped. So this module does the streaming itself on the file
//! `linuxvideo` negotiated, with the four ioctls of the V4L2 streaming API
//! (`VIDIOC_REQBUFS`, `VIDIOC_QUERYBUF` + `mmap`, `VIDIOC_QBUF` /
//! `VIDIOC_DQBUF`, `VIDIOC_STREAMON` / `OFF`).
//!
//! The structures mirror `<linux/videodev2.h>`; `timeval` comes from `libc`
//! so the layout follows the target (16 bytes on 64-bit, 8 on 32-bit Arm
//! with its 32-bit `time_t`), and the ioctl numbers are computed from the
//! structure sizes as the kernel's `_IOWR` does (the asm-generic encoding
//! of x86 and Arm). Everything unsafe is here, in small functions.

use std::ffi::c_void;
use std::io;
use std::os::fd::AsRawFd;

use linuxvideo::VideoCaptureDevice;

const BUF_TYPE_VIDEO_CAPTURE: u32 = 1;
const MEMORY_MMAP: u32 = 1;
/// `V4L2_BUF_FLAG_ERROR`: the driver says the buffer's data is corrupt.
pub(crate) const BUF_FLAG_ERROR: u32 = 0x0000_0040;

// Fields the kernel reads or writes but this code does not touch still
// hold the layout.
#[allow(dead_code)]
#[repr(C)]
struct RequestBuffers {
    count: u32,
    type_: u32,
    memory: u32,
    capabilities: u32,
    flags: u8,
    reserved: [u8; 3],
}

// Fields the kernel reads or writes but this code does not touch still
// hold the layout.
#[allow(dead_code)]
#[repr(C)]
struct Timecode {
    type_: u32,
    flags: u32,
    frames: u8,
    seconds: u8,
    minutes: u8,
    hours: u8,
    userbits: [u8; 4],
}

// Fields the kernel reads or writes but this code does not touch still
// hold the layout.
#[allow(dead_code)]
#[repr(C)]
union BufferMemory {
    offset: u32,
    userptr: libc::c_ulong,
    planes: *mut c_void,
    fd: i32,
}

// Fields the kernel reads or writes but this code does not touch still
// hold the layout.
#[allow(dead_code)]
#[repr(C)]
struct Buffer {
    index: u32,
    type_: u32,
    bytesused: u32,
    flags: u32,
    field: u32,
    timestamp: libc::timeval,
    timecode: Timecode,
    sequence: u32,
    memory: u32,
    m: BufferMemory,
    length: u32,
    reserved2: u32,
    request_fd: i32,
}

impl Buffer {
    /// A zeroed buffer description for capture by mmap.
    fn capture(index: u32) -> Self {
        // SAFETY: every field is an integer, an integer array or a union of
        // integers and a pointer, for all of which zero is a valid value.
        let mut buffer: Buffer = unsafe { std::mem::zeroed() };
        buffer.index = index;
        buffer.type_ = BUF_TYPE_VIDEO_CAPTURE;
        buffer.memory = MEMORY_MMAP;
        buffer
    }
}

/// `_IOC(dir, 'V', nr, size)` in the asm-generic layout: 2 direction bits,
/// 14 size bits, 8 type bits, 8 number bits.
const fn ioc(dir: u64, nr: u64, size: usize) -> u64 {
    (dir << 30) | ((size as u64) << 16) | ((b'V' as u64) << 8) | nr
}
const IOC_WRITE: u64 = 1;
const IOC_READ_WRITE: u64 = 3;
const VIDIOC_REQBUFS: u64 = ioc(IOC_READ_WRITE, 8, size_of::<RequestBuffers>());
const VIDIOC_QUERYBUF: u64 = ioc(IOC_READ_WRITE, 9, size_of::<Buffer>());
const VIDIOC_QBUF: u64 = ioc(IOC_READ_WRITE, 15, size_of::<Buffer>());
const VIDIOC_DQBUF: u64 = ioc(IOC_READ_WRITE, 17, size_of::<Buffer>());
const VIDIOC_STREAMON: u64 = ioc(IOC_WRITE, 18, size_of::<libc::c_int>());
const VIDIOC_STREAMOFF: u64 = ioc(IOC_WRITE, 19, size_of::<libc::c_int>());

/// `ioctl(fd, request, arg)`, retried when a signal interrupts it.
///
/// # Safety
/// `T` must be the structure `request` expects.
unsafe fn ioctl<T>(fd: i32, request: u64, arg: &mut T) -> io::Result<()> {
    loop {
        // SAFETY: the caller guarantees `arg` is what `request` reads and
        // writes; it is a live, exclusive reference for the call.
        if unsafe { libc::ioctl(fd, request as libc::Ioctl, arg as *mut T) } != -1 {
            return Ok(());
        }
        let error = io::Error::last_os_error();
        if error.kind() != io::ErrorKind::Interrupted {
            return Err(error);
        }
    }
}

/// One driver buffer mapped into this process.
struct Mapping {
    ptr: *mut c_void,
    length: usize,
}

/// What `VIDIOC_DQBUF` said about a filled buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dequeued {
    pub index: u32,
    pub bytes_used: usize,
    pub flags: u32,
    /// The buffer timestamp, seconds on the clock its flags name.
    pub stamp_s: f64,
    pub sequence: u32,
}

/// A streaming capture device: owns the device file and its mapped buffers.
pub(crate) struct MmapStream {
    /// Unmapped in `Drop`, while `device` (the file they belong to) is
    /// still open; the file closes after, when the field drops.
    maps: Vec<Mapping>,
    device: VideoCaptureDevice,
}

impl MmapStream {
    /// Requests `count` mmap buffers (the driver may give fewer, at least
    /// 2), maps and queues them all, and starts streaming.
    pub(crate) fn start(device: VideoCaptureDevice, count: u32) -> io::Result<Self> {
        let fd = device.as_raw_fd();
        let mut request = RequestBuffers {
            count,
            type_: BUF_TYPE_VIDEO_CAPTURE,
            memory: MEMORY_MMAP,
            capabilities: 0,
            flags: 0,
            reserved: [0; 3],
        };
        // SAFETY: VIDIOC_REQBUFS takes a v4l2_requestbuffers.
        unsafe { ioctl(fd, VIDIOC_REQBUFS, &mut request)? };
        if request.count < 2 {
            return Err(io::Error::other(format!(
                "the driver gave {} capture buffers; streaming needs at least 2",
                request.count
            )));
        }
        let mut stream = Self {
            maps: Vec::with_capacity(request.count as usize),
            device,
        };
        for index in 0..request.count {
            let mut buffer = Buffer::capture(index);
            // SAFETY: VIDIOC_QUERYBUF takes a v4l2_buffer.
            unsafe { ioctl(fd, VIDIOC_QUERYBUF, &mut buffer)? };
            // SAFETY: maps the region the driver just described for this
            // buffer (its `m.offset` is the one meaningful for MMAP
            // buffers); the result is checked before use.
            let ptr = unsafe {
                libc::mmap(
                    std::ptr::null_mut(),
                    buffer.length as usize,
                    libc::PROT_READ,
                    libc::MAP_SHARED,
                    fd,
                    buffer.m.offset as libc::off_t,
                )
            };
            if ptr == libc::MAP_FAILED {
                return Err(io::Error::last_os_error());
            }
            stream.maps.push(Mapping {
                ptr,
                length: buffer.length as usize,
            });
            stream.queue(index)?;
        }
        let mut kind = BUF_TYPE_VIDEO_CAPTURE as libc::c_int;
        // SAFETY: VIDIOC_STREAMON takes the buffer type as an int.
        unsafe { ioctl(fd, VIDIOC_STREAMON, &mut kind)? };
        Ok(stream)
    }

    /// Hands buffer `index` back to the driver to fill.
    pub(crate) fn queue(&mut self, index: u32) -> io::Result<()> {
        let mut buffer = Buffer::capture(index);
        // SAFETY: VIDIOC_QBUF takes a v4l2_buffer.
        unsafe { ioctl(self.device.as_raw_fd(), VIDIOC_QBUF, &mut buffer) }
    }

    /// Waits up to `timeout_s` for a filled buffer; `false` on timeout.
    pub(crate) fn wait(&self, timeout_s: f64) -> io::Result<bool> {
        let mut poll = libc::pollfd {
            fd: self.device.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        let timeout_ms = (timeout_s * 1e3).ceil().clamp(0.0, f64::from(i32::MAX)) as libc::c_int;
        loop {
            // SAFETY: one valid pollfd.
            let ready = unsafe { libc::poll(&mut poll, 1, timeout_ms) };
            if ready >= 0 {
                if poll.revents & (libc::POLLERR | libc::POLLHUP | libc::POLLNVAL) != 0 {
                    return Err(io::Error::other("the device reported an error (disconnected?)"));
                }
                return Ok(ready > 0);
            }
            let error = io::Error::last_os_error();
            if error.kind() != io::ErrorKind::Interrupted {
                return Err(error);
            }
        }
    }

    /// Takes the oldest filled buffer from the driver; it stays out of the
    /// queue until [`MmapStream::queue`] gives it back.
    pub(crate) fn dequeue(&mut self) -> io::Result<Dequeued> {
        let mut buffer = Buffer::capture(0);
        // SAFETY: VIDIOC_DQBUF takes a v4l2_buffer.
        unsafe { ioctl(self.device.as_raw_fd(), VIDIOC_DQBUF, &mut buffer)? };
        let length = self.maps.get(buffer.index as usize).map_or(0, |m| m.length);
        Ok(Dequeued {
            index: buffer.index,
            bytes_used: (buffer.bytesused as usize).min(length),
            flags: buffer.flags,
            stamp_s: buffer.timestamp.tv_sec as f64 + buffer.timestamp.tv_usec as f64 * 1e-6,
            sequence: buffer.sequence,
        })
    }

    /// The bytes of a dequeued buffer: those the driver used, or the whole
    /// buffer if it reported none (some drivers leave `bytesused` 0 for
    /// fixed-size formats).
    pub(crate) fn data(&self, dequeued: &Dequeued) -> &[u8] {
        let Some(map) = self.maps.get(dequeued.index as usize) else {
            return &[];
        };
        let len = if dequeued.bytes_used == 0 {
            map.length
        } else {
            dequeued.bytes_used
        };
        // SAFETY: the mapping is `map.length` readable bytes, alive while
        // `self` is; the driver does not write a dequeued buffer until it
        // is queued again, which needs `&mut self`.
        unsafe { std::slice::from_raw_parts(map.ptr as *const u8, len) }
    }
}

impl Drop for MmapStream {
    fn drop(&mut self) {
        let fd = self.device.as_raw_fd();
        let mut kind = BUF_TYPE_VIDEO_CAPTURE as libc::c_int;
        // SAFETY: VIDIOC_STREAMOFF takes the buffer type as an int; it
        // takes every buffer back from the driver, so unmapping is safe.
        // A failure leaves nothing to do but unmap anyway.
        let _ = unsafe { ioctl(fd, VIDIOC_STREAMOFF, &mut kind) };
        for map in self.maps.drain(..) {
            // SAFETY: unmaps exactly what `start` mapped, once.
            unsafe { libc::munmap(map.ptr, map.length) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The numbers `<linux/videodev2.h>` gives on 64-bit Linux.
    #[cfg(target_pointer_width = "64")]
    #[test]
    fn ioctl_numbers_match_the_kernel_headers() {
        assert_eq!(size_of::<Buffer>(), 88);
        assert_eq!(VIDIOC_REQBUFS, 0xC014_5608);
        assert_eq!(VIDIOC_QUERYBUF, 0xC058_5609);
        assert_eq!(VIDIOC_QBUF, 0xC058_560F);
        assert_eq!(VIDIOC_DQBUF, 0xC058_5611);
        assert_eq!(VIDIOC_STREAMON, 0x4004_5612);
        assert_eq!(VIDIOC_STREAMOFF, 0x4004_5613);
    }
}
